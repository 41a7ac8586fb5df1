"""Process plumbing: safe file writes, interrupts and signals, BLAS threads."""
