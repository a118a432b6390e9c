# Status of one component.

byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3

byte level          # one of OK, WARN, ERROR, STALE
string name         # component name, convention "node: component"
string message      # short human-readable summary
string hardware_id  # hardware identifier; "" if none
KeyValue[] values   # further values, as text
