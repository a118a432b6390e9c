# Band PSDs of one accelerometer channel for one passage: the model prediction with its bounds,
# and (on the measured-bands topic) the measured band PSDs.
# Every array has one entry per band, in increasing frequency; all arrays have the same length.

std_msgs/Header header        # stamp: time of the prediction
string passage_id             # TrainPassage.passage_id
string channel                # sensor channel, AccelerationBlock.sensor_id
float64[] band_centre_hz      # [Hz] exact band centre frequency
float64[] band_lower_hz       # [Hz] lower band edge
float64[] band_upper_hz       # [Hz] upper band edge
float64[] predicted_psd       # [(m/s^2)^2/Hz] band-averaged predicted acceleration PSD
float64[] lower_psd           # [(m/s^2)^2/Hz] lower bound of the prediction (model uncertainty)
float64[] upper_psd           # [(m/s^2)^2/Hz] upper bound of the prediction (model uncertainty)
float64[] measured_psd        # [(m/s^2)^2/Hz] band-averaged measured PSD; empty on predicted bands
