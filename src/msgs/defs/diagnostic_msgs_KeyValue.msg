# One named value of a diagnostic status.

string key    # value name
string value  # value as text
