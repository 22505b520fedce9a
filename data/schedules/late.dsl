# "We're late": accelerate to the limit; change to the faster (left) lane only
# if the leader blocks us.
# Context: 2 lanes, ego in lane 0, limit 30 m/s, ego at 20 m/s.
schedule version 1
behaviours [accelerate, keep_lane]
intents [accelerate, keep_lane]
rationale "The passenger is late: drive at the limit, and pass on the left only if a slower leader blocks us."

step hurry {
  plan accelerate(target_speed = 30 m/s, accel = 1.5 m/s^2)
  done when any(planner_is(done), speed >= 29.5 m/s)
  timeout 10 s -> skip
  next cruise
}

step cruise {
  plan keep_lane(target_speed = 30 m/s)
  done when elapsed >= 8 s
  timeout 9 s -> skip
  next end
}

step pass_left {
  plan change_left(target_speed = 30 m/s)
  start when all(gap(left, front) >= 25 m, gap(left, rear) >= 15 m, ttc(left_rear) > 4 s) hold keep_lane()
  done when all(in_lane(target), planner_is(done))
  timeout 10 s -> abort
  next cruise
}

guard leader_blocks {
  when all(gap(current, front) <= 40 m, rel_speed(lead) <= -3 m/s, lane_exists(left))
  for 1 s
  then goto pass_left
}
