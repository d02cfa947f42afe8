# Built-in nodes only: runs without a vehicle (`icedock tick missions/examples/retry_demo.yaml`).
# A docking attempt that fails on approach; the recovery switches to the final stage and the
# retried attempt succeeds.  Ends SUCCESS with stage: final, docked: true, after 0.6 s.
main: RetryDemo
trees:
  RetryDemo:
    Sequence:
      - SetBlackboard: {value: approach, output_key: '{stage}'}
      - RecoveryNode:
          number_of_retries: 2
          children:
            - SubTree: {id: Attempt, stage: '{stage}'}
            - SetBlackboard: {name: switch_stage, value: final, output_key: '{stage}'}
      - SetBlackboard: {value: true, output_key: '{docked}'}
  Attempt:
    Sequence:
      - Timeout:
          msec: 1000
          child:
            Sleep: {msec: 300}
      - Switch2:
          variable: '{stage}'
          case_1: approach
          case_2: final
          children:
            - AlwaysFailure
            - AlwaysSuccess
            - AlwaysFailure
