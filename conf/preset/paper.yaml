# @package _global_
# The paper's sizes: coarse 224 px over 14.8 m, fine 84 px over 2.77 m (a GPU preset for training).
obs:
  coarse_px: 224
  coarse_m: 14.784       # 224 px x 6.6 cm (the paper rounds to 14.8 m)
  fine_px: 84
  fine_m: 2.772          # 84 px x 3.3 cm
