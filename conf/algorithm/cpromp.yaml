# Constrained ProMPs (Frank et al., T-RO 2021): q(w) = N(mu, L L^T) minimising KL(q || pi_d) under per-step chance
# constraints (task.chance_constraints), by L-BFGS on the Lagrangian and multiplicative multiplier updates; no rollouts.
name: cpromp
alpha: 0.05       # per step: near an obstacle at most alpha, at a goal at least 1 - alpha
margin: 0.0       # m: a repeller's event is "within margin of the obstacle" (0: touching it)
lr: 1.0           # multiplier update lambda <- lambda exp(lr c)
lambda0: 20.0     # initial multiplier per step of an every-step constraint (each constraint starts at the same total)
max_outer: 10     # multiplier updates at most
sub_iters: 100    # L-BFGS iterations per multiplier update at most
step_stride: 1    # constrain every step_stride-th time step (1: all)
