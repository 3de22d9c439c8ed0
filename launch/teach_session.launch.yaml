# The teaching session of `make demo` (scenario teach_session: Papers I, II, IV, V on the peg-in-hole
# task; IRLC, Paper III, runs offline after it and is not a node): the impedance controller's torque
# goes through the SCBF filter (mode both), the classifier labels the contacts, the simulated person
# guides the robot as the script tells, the supervisor runs the script.
#   ros2 launch pandahrc teach_session.launch.yaml clock_mode:=realtime
# The values are those of config/scenarios/teach_session.yaml and its task (a test checks they agree).
launch:
  - arg:
      name: clock_mode
      default: lockstep
      description: lockstep (simulated time) or realtime (wall clock 1 kHz)
      choice: [{value: lockstep}, {value: realtime}]
  - arg:
      name: max_sim_time
      default: "16.0"
      description: the hardware stops stepping at this simulated time [s] (0 = never)
  - node:
      pkg: pandahrc
      exec: hardware_node
      name: hardware
      output: screen
      param:
        - from: $(find-pkg-share pandahrc)/config/hardware_node.yaml
        - {name: clock_mode, value: $(var clock_mode)}
        - {name: max_sim_time, value: $(var max_sim_time)}
        - {name: q0, value: [0.0, -0.7854, 0.0, -2.3562, 0.0, 1.5708, 1.5708]}
        - {name: wait_for_applied_wrench, value: true}
        - name: scene
          type: str
          value: |
            scene:
              floor: true
              tool:
                name: peg
                type: cylinder
                size: [0.01, 0.04]
                pos: [0.0, 0.0, 0.1134]
                rgba: [0.75, 0.75, 0.8, 1]
              objects:
              - name: hole_wall_px
                type: box
                size: [0.02375, 0.06, 0.1]
                pos: [0.45625, 0.15, 0.1]
                rgba: [0.55, 0.45, 0.35, 1]
              - name: hole_wall_nx
                type: box
                size: [0.02375, 0.06, 0.1]
                pos: [0.38375, 0.15, 0.1]
                rgba: [0.55, 0.45, 0.35, 1]
              - name: hole_wall_py
                type: box
                size: [0.0125, 0.02375, 0.1]
                pos: [0.42, 0.18625, 0.1]
                rgba: [0.55, 0.45, 0.35, 1]
              - name: hole_wall_ny
                type: box
                size: [0.0125, 0.02375, 0.1]
                pos: [0.42, 0.11375, 0.1]
                rgba: [0.55, 0.45, 0.35, 1]
              - name: hole_bottom
                type: box
                size: [0.0125, 0.0125, 0.086]
                pos: [0.42, 0.15, 0.086]
                rgba: [0.55, 0.45, 0.35, 1]
              - name: camera
                type: sphere
                size: [0.05]
                pos: [0.6, 0.3, 0.22]
                rgba: [0.15, 0.15, 0.18, 1]
                obstacle: true
              - name: camera_stand
                type: cylinder
                size: [0.012, 0.085]
                pos: [0.6, 0.3, 0.085]
                rgba: [0.3, 0.3, 0.3, 1]
              - name: head
                type: sphere
                size: [0.1]
                pos: [0.06, 0.34, 0.7]
                rgba: [0.9, 0.75, 0.6, 0.7]
                obstacle: true
  - node:
      pkg: pandahrc
      exec: cartesian_impedance_controller
      name: cartesian_impedance_controller
      output: screen
      param:
        - from: $(find-pkg-share pandahrc)/config/cartesian_impedance_controller.yaml
        - {name: stiffness, value: [150.0, 150.0, 150.0, 15.0, 15.0, 15.0]}
        - {name: damping, value: [50.0, 50.0, 50.0, 10.0, 10.0, 10.0]}
        - {name: q_nullspace, value: [0.0, -0.7854, 0.0, -2.3562, 0.0, 1.5708, 1.5708]}
        - {name: nullspace_stiffness, value: 10.0}
        - {name: nullspace_pinv_damping, value: 0.0}
        - {name: nullspace_motion_amplitude, value: 0.1}
        - {name: nullspace_motion_period, value: 1.0}
      remap:
        - {from: /hardware/torque_command, to: /cbf_safety_filter/nominal_torque}
  - node:
      pkg: pandahrc
      exec: cbf_safety_filter
      name: cbf_safety_filter
      output: screen
      param:
        - from: $(find-pkg-share pandahrc)/config/cbf_safety_filter.yaml
        - {name: mode, value: both}
        - {name: dof, value: 7}
        - {name: stiffness, value: [150.0, 150.0, 150.0, 15.0, 15.0, 15.0]}
        - {name: damping, value: [50.0, 50.0, 50.0, 10.0, 10.0, 10.0]}
        - {name: nullspace_stiffness, value: 10.0}
        - {name: q_desired, value: [0.0, -0.7854, 0.0, -2.3562, 0.0, 1.5708, 1.5708]}
        - {name: sphere_obstacles, value: [0.6, 0.3, 0.22, 0.05, 0.06, 0.34, 0.7, 0.1]}
        - {name: obstacle_names, value: [camera, head]}
        - {name: protected_geometry, value: hand}
        - {name: protection_clearance, value: 0.0}
        - {name: safety_distance, value: 0.05}
        - {name: braking_acceleration, value: 10.0}
        - {name: gamma, value: 1.0}
        - {name: exponent, value: 3}
        - {name: activation_distance, value: 0.3}
        - {name: protected_tool, value: [0.0, 0.0, 0.0734, 0.0, 0.0, 0.1534, 0.01]}
  - node:
      pkg: pandahrc
      exec: contact_classifier
      name: contact_classifier
      output: screen
      param:
        - from: $(find-pkg-share pandahrc)/config/contact_classifier.yaml
        - {name: N, value: 500}
        - {name: w_min, value: 10.0}
        - {name: w_max, value: 100.0}
        - {name: F_th, value: 0.08}
        - {name: gamma, value: 6.2}
        - {name: mode, value: robust}
        - {name: cos_collision, value: 0.0}
        - {name: tool_radius, value: 0.07}
  - node:
      pkg: pandahrc
      exec: human_operator
      name: human_operator
      output: screen
      param:
        - from: $(find-pkg-share pandahrc)/config/human_operator.yaml
        - {name: profiles_file, value: $(find-pkg-share pandahrc)/config/operators/teach_session.yaml}
        - {name: profile, value: demonstrator}
        - {name: body, value: panda_hand}
        - {name: point_in_body, value: [0.0, 0.0, 0.1034]}
  - node:
      pkg: pandahrc
      exec: teach_supervisor
      name: teach_supervisor
      output: screen
      param:
        - from: $(find-pkg-share pandahrc)/config/teach_supervisor.yaml
        - name: script
          type: str
          value: |
            aim_tolerance: 0.001
            grab_delay: 0.6
            guidance:
            - hold: 2.0
              position: [0.56, 0.27, 0.28]
            - aim: true
              hold: 1.5
              position: [0.42, 0.15, 0.27]
            - hold: 2.0
              position: [0.42, 0.15, 0.225]
            max_corrections: 3
            settle: 0.8
            task:
            - position: [0.455, 0.15, 0.3]
              t: 1.8
            - position: [0.455, 0.15, 0.235]
              t: 2.8
        - {name: hole_axis, value: [0.42, 0.15]}
        - {name: tip_offset, value: 0.05}
        - {name: task_stiffness, value: [150.0, 150.0, 150.0, 15.0, 15.0, 15.0]}
        - {name: task_damping, value: [50.0, 50.0, 50.0, 10.0, 10.0, 10.0]}
        - {name: teach_stiffness, value: [5.0, 5.0, 5.0, 50.0, 50.0, 50.0]}
        - {name: teach_damping, value: [10.0, 10.0, 10.0, 3.0, 3.0, 3.0]}
