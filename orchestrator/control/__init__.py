"""Outer controllers: from poses to cells, masses, centroids, costs and setpoints. Pure numerics."""
