# One identified parameter of the track state with its confidence interval.

string name        # e.g. "k0_scale", "pad_k0"
float64 value      # maximum-likelihood estimate, in unit
float64 lower      # lower end of the interval, in unit; -inf = open (beyond the identified range)
float64 upper      # upper end of the interval, in unit; +inf = open (beyond the identified range)
string unit        # SI unit of value, lower, upper ("1" = dimensionless)
