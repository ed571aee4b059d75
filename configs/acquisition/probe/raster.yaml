# Baseline: a uniform raster from the corner, column by column.
_target_: tactgp.acquisition.UniformRaster
_partial_: true
