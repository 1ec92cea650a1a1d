"""Warp kernels of warpcat (installed as ``warpcat.kernels``)."""
