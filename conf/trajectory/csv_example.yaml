# The shipped example waypoints (conf/waypoints/loop.csv: 30 s at 10 Hz).
kind: csv
path: ${wmr_conf:}/waypoints/loop.csv
smoothing: null
time_column: t
