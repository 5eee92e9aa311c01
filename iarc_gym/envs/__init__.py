"""Gymnasium faces of the suite: spaces, observations and rewards over the batched world."""
