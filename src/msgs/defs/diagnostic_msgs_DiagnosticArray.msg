# Diagnostic statuses of a device or node, published on /diagnostics.

std_msgs/Header header       # stamp: time of the report
DiagnosticStatus[] status    # one entry per component
