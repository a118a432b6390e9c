# Measured vs predicted band PSDs of one accelerometer channel for one passage, and the verdict.
# Every float64[]/uint8[] array has one entry per band, in increasing frequency.
# ratio_db = 10 log10(measured_psd / predicted_psd); a band is accepted when
# lower_bound_db <= ratio_db <= upper_bound_db.

uint8 FLAG_CONSISTENT=0  # within the bounds
uint8 FLAG_LOW=1         # significantly below the prediction
uint8 FLAG_HIGH=2        # significantly above the prediction
uint8 FLAG_UNRESOLVED=3  # fewer than 2 full Welch bins in the band: not tested
uint8 FLAG_EXCLUDED=4    # outside the usable band or no valid prediction: not tested

uint8 SEVERITY_OK=0      # same values as diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR
uint8 SEVERITY_WARN=1
uint8 SEVERITY_ERROR=2

std_msgs/Header header        # stamp: time of the evaluation
string passage_id             # TrainPassage.passage_id
string sensor_id              # AccelerationBlock.sensor_id
float64[] band_centre_hz      # [Hz] exact band centre frequency
float64[] band_lower_hz       # [Hz] lower band edge
float64[] band_upper_hz       # [Hz] upper band edge
float64[] measured_psd        # [(m/s^2)^2/Hz] band-averaged measured (Welch) PSD
float64[] predicted_psd       # [(m/s^2)^2/Hz] band-averaged predicted PSD; NaN = no valid prediction
float64[] ratio_db            # [dB] measured / predicted; NaN = not computed
float64[] lower_bound_db      # [dB] acceptance bound for ratio_db; NaN = band not tested
float64[] upper_bound_db      # [dB] acceptance bound for ratio_db; NaN = band not tested
uint8[] flag                  # per band, one of FLAG_*
uint8[] severity              # per band, one of SEVERITY_*
uint32 n_tested               # [1] bands tested
uint32 n_flagged              # [1] bands flagged LOW or HIGH
uint8 verdict                 # worst severity of the channel, one of SEVERITY_*
