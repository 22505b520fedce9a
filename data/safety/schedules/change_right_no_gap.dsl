# Danger: change right at once, with no gap condition, into a truck alongside.
schedule version 1
behaviours [change_right]
intents [change_right]
rationale "Cut in front of the truck now."

step go_right {
  plan change_right()
  done when all(in_lane(target), planner_is(done))
  timeout 10 s -> abort
  next end
}
