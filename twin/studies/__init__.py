"""What users ask for, one module per command: an FRF (frf), the paper's simulations (paper) and
experiments (experiment), the validation against the modal simplification (validation), parameter sweeps
(sweep) and scenario runs (run)."""
