# Seeded procedural apartments (the default; works on a fresh machine).
source: procedural
split: train           # train | test: disjoint seed families
num_scenes: 100        # pool size of the split
base_seed: 0
apartment: {}          # ApartmentConfig overrides, e.g. {max_rooms: 6}
