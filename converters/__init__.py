"""Converters between the ZRP description and URDF, MJCF and DH tables."""
