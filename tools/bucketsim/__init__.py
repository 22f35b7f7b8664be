"""bucketsim: synthetic dig-cycle CAN traces for testing bucketd.

geometry: machine INI, inverse kinematics, true sigma, singular places.
cycle:    keyframed dig cycles at realistic cylinder speeds.
sensors:  the sensor model and its faults.
trace:    encoding with the DBC (cantools), writing with python-can.
scenarios: the presets of tools/tracegen.
"""
