"""Learners: Pi-learning, Q-learning and bandits, as plugins of bagbot."""
