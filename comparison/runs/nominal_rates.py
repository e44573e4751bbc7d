"""Nominal speeds of the solvers, for estimates made before a campaign has measured its
own, on a machine where the reference sweep (`machine-speed.sh`, `flume bench sph`'s
`reference_sweeps_per_s`) reads about 1.25e7.

SPH: per thread, fluid particle-evaluations of the rates per second for a large run, plus
a fixed cost per evaluation of every particle's rates (the step's serial work and its
parallel regions' launches), which dominates small runs. Measured on the shipped mud flume
with one thread per run (session 19): the 1.25 mm, 12 deg pair, about 36,000 and 47,000
fluid particles, 2.01e6 and 2.08e6 evaluations/s (`machine-speed.sh` 1.14e7, the other
core running a second 1.25 mm pair); the quick campaign's 5 mm pairs, about 1,350 fluid
particles, 1.0e6 to 1.4e6 (`machine-speed.sh` about 9e6). A cost in evaluations E over n
evaluations of the whole fluid then takes E / rate + n x overhead seconds.
DEM: LIGGGHTS atom-steps per second per rank (1.3e7 on 2 ranks).
"""

SPH_PARTICLE_STEPS_PER_S_PER_THREAD = 2.1e6
SPH_SECONDS_PER_EVALUATION = 3e-4
DEM_ATOM_STEPS_PER_S_PER_RANK = 6.5e6
