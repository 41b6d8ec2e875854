"""Learners: Pi-learning, Q-learning and bandits, as plugins of bagbot.

The built-ins register through ``learners.plugin``; ``learners.persistence``
saves and loads any learner as JSON; ``learners.testing.check_learner`` is the
conformance check every learner must pass. See docs/learners.md.
"""
