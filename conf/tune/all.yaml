# @package _global_
# python -m wmr_exp +tune=all: one study per controller with a file in conf/tune/ (all but this
# one and protocol.yaml), one after the other, each with the protocol's budget. The command
# line expands it (wmr_exp.cli); composed on its own this file adds nothing.
