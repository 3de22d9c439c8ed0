"""Paper III's experiments (iterative reference learning): the tasks, the demonstrating person,
one execution of a reference and the learning campaign, on ``cartesian_impedance_controller``
through the nodes or the direct closed loop."""
