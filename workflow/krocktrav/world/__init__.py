"""Terrain: map specs, families, DEM import, the heightmap array, heightfields, previews."""
