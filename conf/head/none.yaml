# @package model.head
# Map-only: no prediction head, no direction input for the policy.
name: none
weight: 0.0
temperature: 1.0
state_slots: []      # it reads none (a config from before the key: see mosab/removed.py)
