"""continuumlab.experiments."""
