"""`auv-experiment`: plant and controller in one process, the paper's reproduction."""
