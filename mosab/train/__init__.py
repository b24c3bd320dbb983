"""Training: PPO with a shared encoder and a prediction head, curricula, gradient stopping."""
