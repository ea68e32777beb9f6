"""continuumlab.evaluate."""
