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
DEM: LIGGGHTS atom-steps per second per rank. The 3D slab: 1.3e7 on 2 ranks split across
its width. 2D decks (grains in one plane): one rank, the full-size avalanche's deck
1.08e7 with the cores free (`machine-speed.sh` 1.07e7, session 10), the quick campaign's
2D pairs 1.1e7 to 1.3e7 (about 9e6, session 18); their ranks split the box along the chute
(there is no width to split), measured in DEM_2D_RANK_SPEEDUP.
Measured with the cores free (session 20, `machine-speed.sh` 9.8e6 to 1.28e7 around it):
`flume bench sph --particles 50000` ran 3.06e6 to 3.57e6 particle-steps/s on one thread,
3.30e6 to 4.31e6 on two (1.08 to 1.37 x), and two one-thread runs side by side 2.61e6
and 2.44e6 each (5.05e6 together); a 2D grain run of the quick campaign's scene (2,031
grains, 0.15 s) 1.61e7 atom-steps/s on one rank and 1.49e7 on two. So on 2 cores two
cases side by side, one thread or rank each, do more than one case on both.
"""

SPH_PARTICLE_STEPS_PER_S_PER_THREAD = 2.1e6
SPH_SECONDS_PER_EVALUATION = 3e-4
DEM_ATOM_STEPS_PER_S_PER_RANK = 6.5e6
DEM_2D_ATOM_STEPS_PER_S_PER_RANK = 1.2e7
DEM_2D_RANK_SPEEDUP = {1: 1.0, 2: 0.93}
# a case's speed-up on N threads over one (more threads: taken as N)
SPH_THREAD_SPEEDUP = {1: 1.0, 2: 1.2}
