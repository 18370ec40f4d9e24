"""MAVLink 2 signing keys for the ground tools: ``auv-gcs keygen``."""
