# Waypoints t,x,y from a CSV, smoothed by a quintic spline, differentiated analytically.
# Relative paths are taken from the directory you run from.
kind: csv
path: ???
smoothing: null
time_column: t
