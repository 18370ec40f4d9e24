"""Ground-station side tools: offline experiments, mission upload, MCAP logging, analysis."""
