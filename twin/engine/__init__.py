"""How the plant is stepped: the MuJoCo loop (simulation), the modal plant (modal_plant), the batch engine
(batch), the dwell to steady state and the refinement of maxima (stepped_sine), FRF jobs (jobs), the one
factory of plants and controllers (factory), the experiments' measurement chain (measured), cycle
evaluation (evaluation) and worker processes (processes)."""
