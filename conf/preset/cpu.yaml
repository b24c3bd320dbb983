# @package _global_
# Crops sized for 2 CPU cores: the same extents at lower resolution (the prototype
# measured paper-size crops ~14x slower per training sample on CPU).
obs:
  coarse_px: 64
  coarse_m: 14.784       # 7 cells per pixel (priority pooling keeps thin walls)
  fine_px: 48
  fine_m: 3.168          # 2 cells per pixel (2.77 m would need 4 reads per pixel)
