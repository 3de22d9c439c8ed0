"""Paper II's peg-in-hole experiments: the task, episodes, scenarios and the evaluation campaign.

An episode runs on the one closed loop (:func:`pandahrc.experiments.closed_loop.run_closed_loop`)
or through the real nodes (:func:`pandahrc.scenarios.chain.run_chain`): the Cartesian
impedance controller following the reference trajectory, the contact classifier reading the
robot's embedded sensors, and a scripted person as an input.
"""
