# SGoLAM for continuous actions with a perfect semantic camera (mosab/agents/sgolam.py).
name: sgolam
replan_hz: 2.0           # replans per second, and whenever the seen targets change
lookahead_m: 0.3         # carrot distance along the plan (SGoLAM: min_waypoint_spacing 3 x 0.1 m)
inflate_m: 0.0           # obstacle inflation beyond the robot radius (world.robot.radius_m)
margin_m: 0.2            # plans keep this clearance where the passage allows ...
penalty: 4.0             # ... extra cost factor at zero clearance
initial_scan: true       # 360 deg in place at the start (SGoLAM: 12 x 30 deg)
frontier: largest        # largest cluster's medoid (SGoLAM) | nearest
target_reach_m: 0.5      # plan to free cells this close to a seen target (found within 1.3 m)
frontier_reached_m: 0.5  # a chosen frontier this close that is still there is given up
blacklist_m: 0.5         # radius of the frontier cells given up around it
stall_s: 10.0            # less than stall_m of progress in stall_s towards a frontier: give it up
stall_m: 0.25
follower:                # mosab/agents/follower.py
  turn_deg: 20.0         # turn in place beyond this heading error (SGoLAM's angle_th)
  k_angular: 2.0         # w = k * error
  speed: 1.0             # v = speed * cos(error)
  stuck_s: 0.5           # commanded forward this long with < stuck_m progress: stuck
  stuck_m: 0.05
  backup_s: 0.5          # recovery: back up, then turn in place
  backup_speed: 0.5
  recover_turn_deg: 30.0
  keep_sign_s: 3.0       # a new recovery this soon keeps the last turn direction
