# Training on a mix: procedural apartments and, when ../shared/scenes is present,
# the iGibson floor plans of the same split (each part drawn by its weight).
source: mix
split: train             # every part's split (seen = train, unseen = test)
parts:
  procedural: {source: procedural, num_scenes: 100, base_seed: 0, weight: 0.75}
  igibson: {source: igibson, root: ../shared/scenes/igibson, wall_erode_m: 0.15, weight: 0.25, optional: true}
