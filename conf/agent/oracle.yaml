# Ground-truth oracle: drives to the closest remaining target along the world's
# clearance-aware shortest path (an upper bound on a perfect waypoint prediction).
name: oracle
lookahead_m: 0.5         # carrot distance on the ground-truth path, kept in line of sight
follower: {}             # PathFollower overrides (mosab/agents/follower.py), e.g. {turn_deg: 20}
