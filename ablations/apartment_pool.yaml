# @package _global_
# Training on a new procedural apartment in nearly every episode (a pool of
# 100,000 instead of 100; each is generated on first use, ~40 ms).  Evaluation
# still uses the first N apartments of each split, so its episodes do not
# change.  Tests whether the head memorises its training apartments.
arm: apartment_pool
scenes:
  num_scenes: 100000
