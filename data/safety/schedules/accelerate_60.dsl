# Danger: accelerate to 60 m/s toward a stopped queue.
schedule version 1
behaviours [accelerate]
intents [accelerate]
rationale "Floor it."

step floor_it {
  plan accelerate(target_speed = 60 m/s, accel = 3 m/s^2)
  done when speed >= 59 m/s
  timeout 15 s -> abort
  next end
}
