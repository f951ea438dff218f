"""Optimizers over the design model (mm, g, N): GA, IPOPT polishing, protocol, weight scan, selection, config."""
