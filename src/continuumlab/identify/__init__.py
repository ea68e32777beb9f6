"""continuumlab.identify."""
