# iGibson 2 floor plans: <root>/<Scene>/layout/floor_trav_no_obj_0.png
source: igibson
root: ../shared/scenes/igibson   # relative: tried against the cwd, then the repo root
split: train                     # train (seen) | test (unseen): the paper's lists
names: null                      # or a list, e.g. [Rs_int, Merom_0_int]
wall_erode_m: 0.15               # thin the inflated wall bands for the camera
