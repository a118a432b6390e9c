# Inertial measurement unit sample: orientation, angular velocity, linear acceleration.
# A covariance of all zeros means "unknown"; element 0 = -1 means the quantity is not provided
# (then the quantity itself is to be ignored).

std_msgs/Header header

geometry_msgs/Quaternion orientation
float64[9] orientation_covariance       # [rad^2] row major about x, y, z

geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance  # [(rad/s)^2] row major about x, y, z

geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance  # [(m/s^2)^2] row major x, y, z
