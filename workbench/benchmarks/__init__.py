"""Speed figures of the workbench, measured (never asserted): the sections of `workbench bench`.

Each function runs one measurement and returns its figures as a dict (seconds, microseconds, counts: the unit is
in the key's name); `workbench.commands.bench` chooses the sections and prints them.

- `workbench.benchmarks.trials`: physics and fingertip-read rates in a held pinch, whole trials and their
  bare-stepping floor, the throughput of a collection on worker processes;
- `workbench.benchmarks.breakdown`: where a trial's wall time goes, call by call;
- `workbench.benchmarks.calls`: the cost of single calls: a physics step under the solver's settings, the motor
  model, the operator's presentation;
- `workbench.benchmarks.meshes`: the objects' signed distance: the meshed objects' grids built, any SDF queried;
- `workbench.benchmarks.evaluation`: the whole evaluation of a paper-sized table, in process and on workers.
"""
