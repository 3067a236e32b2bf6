"""The constants several modules share, each in one place.

| symbol                | code name             | value  | units | source |
|-----------------------|-----------------------|--------|-------|--------|
| Delta t (control)     | ``CONTROL_DT_S``      | 0.02   | s     | Appendix B: 250 steps = 5 s (Sec. 4.2); DESIGN 2 |
| episode length        | ``EPISODE_STEPS``     | 250    | steps | Appendix B |
| g                     | ``GRAVITY_MPS2``      | 9.81   | m/s^2 | the drone's weight, the PM spectrum, k_i = w_i^2 / g |
| sea state -> sigma    | ``SEA_STATE_SIGMA``   | table  | m/s   | Sec. 4.3, Table 2; DESIGN 8 |
| Baseline SS4's state  | ``BASELINE_SEA_STATE``| 4      | -     | Sec. 5.2; DESIGN 7 |
| actor distributions   | ``ACTOR_DISTRIBUTIONS``| gaussian, beta | - | App. B's Gaussian; the Beta an option (``networks.py``) |
| std parameterisations | ``STD_PARAMS``        | exp, sigmoid | - | App. B's exp(p); PKU HARL's sigmoid an option (``networks.py``) |
"""

CONTROL_DT_S = 0.02  # Appendix B / DESIGN 2: 50 Hz control
EPISODE_STEPS = 250  # Appendix B: 5 s episodes
GRAVITY_MPS2 = 9.81

# DESIGN 8: Dryden sigma of each evaluated sea state. 0/4/5 are the paper's (Table 2: sigma 0,
# 4, 7); 7/8/10 scale sigma with the WMO significant wave height of each state.
SEA_STATE_SIGMA = {0: 0.0, 4: 4.0, 5: 7.0, 7: 16.0, 8: 25.0, 10: 40.0}
BASELINE_SEA_STATE = 4  # DESIGN 7: Baseline SS4 always trains in the sea-state-4 conditions
ACTOR_DISTRIBUTIONS = ("gaussian", "beta")  # population.make_actor; HAPPOConfig.distribution
STD_PARAMS = ("exp", "sigmoid")  # how HAPPOConfig.std_param gives the std (networks.Actor.std)
