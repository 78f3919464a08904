# ros2 run rail_dyn rail_dyn_simulator --ros-args -r __ns:=/rail_dyn --params-file config/simulator.params.yaml
# Any scenario field by its dotted name; floats with a decimal point, strings quoted.
# "/**": applies under any namespace. Every parameter is read-only: restart to change it.
/**:
  rail_dyn_simulator:
    ros__parameters:
      scenario: "wayside_wheel_flat"
      output_rate_hz: 10000.0
      pace: 0.0
      record_bag: ""
      match_wait_s: 5.0
      speed_kmh: 100.0
      track:
        ballast:
          reading: "per_rail_seat"
