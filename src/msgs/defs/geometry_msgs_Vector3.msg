# A vector in free space (a direction, not a point). Imu: angular velocity [rad/s], linear acceleration [m/s^2].

float64 x
float64 y
float64 z
