# One policy pi(w): plain REPS for gamma = 0, the KL-regularised REPS of Appendix A.4 for gamma > 0.
name: reps
