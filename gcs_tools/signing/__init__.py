"""MAVLink 2 signing keys for the ground tools: making keys and key files, passphrases
(:mod:`.keys`), and ``auv-gcs keygen`` (:mod:`.cli`)."""
