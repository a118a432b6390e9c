# Slowly varying state of one track section, as used by the track model.

std_msgs/Header header        # stamp: time the state was measured or last changed
string section_id             # track section id
float64 pad_temperature_c     # [degC] rail pad temperature; NaN = not measured
bool generator_installed      # energy-harvesting generators fitted to the rails of this section
string irregularity_class     # rail irregularity spectrum: "aar1".."aar6", "german_low", "german_high"; "" = unknown
