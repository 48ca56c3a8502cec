"""The co-simulation master: outer loop over the transport."""
