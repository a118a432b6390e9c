//! MCAP recording (ROS 2 bag layout), reading and recovery.
