"""tactile workbench: simulated iCub in-hand haptic object recognition."""
