# The two-sub-policy optimiser of Algorithm 1 (pi(w) KL-penalised to pi_d, lambda(a) for the activations).
name: adapter
reward_estimator: joint   # joint | mean: how R(w_i), R(a_i) of eq. 2.5 are approximated
expectation_term: true    # keep -E[R] of eq. 2.6 in the joint dual
delta_a: 0.0              # covariance limiter of lambda(a) (the thesis uses none)
gamma_a: 0.0              # weight of KL(lambda || lambda_0), a prior on the activations centred on "off" (0: none)
