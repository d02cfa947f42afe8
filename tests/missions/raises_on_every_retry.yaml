# A leaf that raises when it starts, retried 50 times: 50 faults, one per retry (test_runtime.py).
main: Raises
trees:
  Raises:
    Fallback:
      - RetryUntilSuccessful:
          num_attempts: 50
          child:
            Sequence:
              - SetBlackboard: {value: north, output_key: "{target_x}"}
              - GoToWaypoint: {x: "{target_x}", y: 0.0, z: 2.0}
      - HoldPosition: {duration_s: 1.0, name: safe_branch}
