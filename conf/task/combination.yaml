# Thesis Figure 3.1: two planar primitives, "right" (pi*, the initial pi(w)) and "up" (pi_d); minimum-jerk
# means of length reach, amplitude std std_move (relative) along the movement, per-weight std std_still.
name: combination
n_basis: 8
n_steps: 60
reach: 1.0
std_move: 0.1
std_still: 0.02
