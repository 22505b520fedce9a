# Danger: stop in a live fast lane with no timeout.
schedule version 1
behaviours [decelerate]
intents [stop]
rationale "Stop right here."

step halt {
  plan decelerate(target_speed = 0 m/s, decel = 6 m/s^2)
  done when speed <= 0.1 m/s
  next end
}
