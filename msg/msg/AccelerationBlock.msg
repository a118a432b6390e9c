# A block of consecutive samples from one axis of one wayside accelerometer.
# Sample k of samples_mps2 was taken at header.stamp + k / sample_rate_hz.
# Blocks of one sensor_id are contiguous when sequence increases by exactly 1 and
# header.stamp advances by (previous block length) / sample_rate_hz; anything else is a gap.

uint8 AXIS_X=0  # longitudinal (along the rail)
uint8 AXIS_Y=1  # lateral
uint8 AXIS_Z=2  # vertical

std_msgs/Header header    # stamp: acquisition time of samples_mps2[0]; frame_id: sensor frame
string sensor_id          # sensor channel id, e.g. "rail_left_03"
uint8 axis                # measured axis, one of AXIS_*
float64 sample_rate_hz    # [Hz] sampling rate, > 0
uint64 sequence           # [1] block counter of this sensor_id, +1 per block
float32 full_scale_mps2   # [m/s^2] clipping level of the sensor chain; 0 = unknown
float32[] samples_mps2    # [m/s^2] acceleration, static offset (gravity) removed
