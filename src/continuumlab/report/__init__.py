"""continuumlab.report."""
