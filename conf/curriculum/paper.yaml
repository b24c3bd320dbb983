# @package curriculum
# p(prediction episode) starts at 0.16; while success over the last 32 episodes > 50%,
# +0.02 every 4 episodes up to 0.72.  gate: all (the paper) or gt (count GT episodes only).
name: paper
start: 0.16
step: 0.02
every: 4
threshold: 0.5
window: 32
cap: 0.72
gate: all
