# Uniform random actions in [-1, 1]^2 (a lower bound).
name: random
