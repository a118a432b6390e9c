# ROS time: seconds and nanoseconds since the Unix epoch (or since clock start for sim time).

int32 sec       # [s] whole seconds
uint32 nanosec  # [ns] in [0, 1e9), added to sec (also for negative times)
