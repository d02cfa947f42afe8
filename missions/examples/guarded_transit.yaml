# Built-in nodes only: `icedock tick missions/examples/guarded_transit.yaml`.
# A reactive guard: the transit (a 2 s Sleep, publishing its state at 2 Hz) runs only while
# `clear` holds, and a Parallel races it against a 1.5 s deadline.  The deadline wins: the
# run ends FAILURE at t = 1.5 s, the running Sleep halted, with state: moving.
main: GuardedTransit
trees:
  GuardedTransit:
    Sequence:
      - SetBlackboard: {value: true, output_key: '{clear}'}
      - Parallel:
          success_count: 1
          failure_count: 1
          children:
            - ReactiveSequence:
                - Precondition:
                    if: clear
                    child: AlwaysSuccess
                - SubTree: {id: Transit, _autoremap: true}
            - Delay:
                delay_msec: 1500
                child: AlwaysFailure
  Transit:
    Sequence:
      - RateController:
          hz: 2.0
          child:
            SetBlackboard: {value: moving, output_key: '{@state}'}
      - Sleep: {msec: 2000}
