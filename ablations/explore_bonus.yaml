# @package _global_
# An exploration term: 0.05 per m² of map the scan turns from unexplored (an
# apartment of ~80 m² pays ~4 in all, against 10 per target found). The paper's
# reward pays only for approaching the closest target, a signal that vanishes
# for an agent that cannot yet tell where the target is; Map-only explores at
# 25% success where frontier exploration (SGoLAM) reaches 68%.
arm: explore_bonus
task:
  reward_explore: 0.05
