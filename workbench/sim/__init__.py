"""The simulation layer: the PyBullet scene, the iCub hand, its fingertip taxels, the operator's presentation and
the hand as a steppable environment (`HandEnv`). It imports only `workbench.objects` and `workbench.core`."""
