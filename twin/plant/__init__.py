"""What is simulated: the bridge, the MR-STMD, its dampers and sensors, the shaker and its excitations.

Parameters and presets (parameters), the MJCF model built from them (model), the ideal and the real MR damper
(dampers, mr_damper), the sensors (sensors), the excitations (excitation), the modal model and its closed
forms (modal), the steady states it predicts (steady_start), scenario files (scenarios) and what a run
gives (record). Nothing here steps a simulation.
"""
