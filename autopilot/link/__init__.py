"""MAVLink identities and the UDP endpoint every process uses to join the sim's port."""
