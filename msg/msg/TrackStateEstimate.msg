# The track state identified from one passage's measured narrow-band spectra, relative to the
# declared state (the configured model with the latest TrackState), and the generalised
# likelihood-ratio test of "as declared" against "changed".

uint8 DECISION_AS_DECLARED=0      # the test accepts the declared state
uint8 DECISION_CHANGED=1          # the test rejects it: the track changed
uint8 DECISION_NOT_IDENTIFIED=2   # no estimate (see message)

std_msgs/Header header            # stamp: time of the evaluation
string section_id                 # TrackState.section_id ("" = none received)
string passage_id                 # TrainPassage.passage_id
string[] sensor_ids               # sensors whose spectra entered the fit
ParameterEstimate[] estimates     # identified parameters with their intervals
float64 interval_confidence       # [1] confidence of the intervals
bool declared_generator           # the declared state has the generator on the rail
bool generator_present            # the best state has the generator on the rail
float64 glrt_statistic            # [1] 2 x log-likelihood ratio, best state vs declared
float64 glrt_threshold            # [1] rejection threshold (chi-square(1) quantile)
float64 false_alarm_probability   # [1] per-passage false-alarm probability of the threshold
float64 p_value                   # [1] chi-square(1) tail probability of glrt_statistic; NaN = not identified
uint8 decision                    # one of DECISION_*
float64 sequential_statistic      # [1] across-passage (CUSUM) statistic; NaN = not computed
float64 deviance_per_bin          # [1] mean Gamma deviance per bin at the estimate (about 1 = good fit)
uint32 n_bins                     # [1] Welch bins used
string message                    # why not identified; "" otherwise
