"""Bounds on numbers the command line and the measurement tools take, in one place."""

#: largest and smallest non-zero encoder resolution or reading noise [m]: no encoder is that
#: coarse and squares of 1e155 overflow; readings in counts of a subnormal dx (1e-320), or
#: residuals normalised by it, are infinite
MAX_NOISE, MIN_NOISE = 1.0, 1e-12
#: default iteration limit of `mrpgen calibrate` and the generated drivers (the hexapod7u
#: planned-design study's weakly identified base heights and U offsets took up to 28
#: iterations; the former default, 20, stopped 2 of its 30 trials)
MAX_ITER = 50
