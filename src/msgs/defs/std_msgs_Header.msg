# Stamp and coordinate frame of stamped data.

builtin_interfaces/Time stamp  # acquisition time of the data
string frame_id                # frame the data is expressed in
