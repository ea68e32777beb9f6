"""continuumlab.robot."""
