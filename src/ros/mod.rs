//! ROS 2 interface types (symtrack_msgs) and their CDR encoding.
