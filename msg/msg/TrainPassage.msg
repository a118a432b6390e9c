# One train passing the monitored track section (axle counter / timetable data).

uint8 DIRECTION_UNKNOWN=0
uint8 DIRECTION_UP=1      # increasing chainage
uint8 DIRECTION_DOWN=2    # decreasing chainage

std_msgs/Header header                 # stamp: time the passage was detected
string passage_id                      # unique id of this passage; referenced by PsdBands and SpectrumDeviation
string train_id                        # operator's train number; "" = unknown
string vehicle_type                    # vehicle model key, e.g. "metro_b"; "" = unknown
float64 speed_mps                      # [m/s] mean speed over the section, >= 0
uint8 direction                        # one of DIRECTION_*
builtin_interfaces/Time passage_start  # first axle over the first sensor
builtin_interfaces/Time passage_end    # last axle past the last sensor
float64[] axle_loads_n                 # [N] static load per axle, first axle first; empty = unknown
