"""cosim.kinematics: the harvester boom's D-H model and joint <-> cylinder transforms.

Pure numpy, no simulation state. Machine data: ``models/harvester.toml``.

    from cosim.kinematics import BoomKinematics
    boom = BoomKinematics.from_toml("harvester.toml")

Variables
    q = (theta1 pitch, theta2 slew, theta3 main, theta4 jib, d5 extension), (rad x4, m)
    c = (L_AB pitch cylinder, theta2 slew, L_CM main cylinder, L_DE jib cylinder, d5),
        (m, rad, m, m, m)

Kinematics
    ``dh`` (5, 4) rows [theta_offset, d_offset, a, alpha], standard D-H
    T_i = Rz(theta) Tz(d) Tx(a) Rx(alpha); ``joint_types`` "RRRRP"; ``base``, ``tool`` (4, 4);
    ``joint_limits`` (5, 2), ``cylinder_limits`` (5, 2), ``joint_rate_limits`` (5,).
    ``forward(q)`` hanging-point pose (4, 4) in {0}; ``frames(q)`` (7, 4, 4): D-H frames 0..5
    and the tool. ``to_cylinders(q)`` / ``to_joints(c)`` exact inverses (closed form, also for
    (N, 5) batches); ``cylinder_jacobian(q)`` dc/dq (5, 5) (cylinder rates and, transposed,
    cylinder forces -> joint torques). ``check_joints`` / ``check_cylinders`` raise ValueError
    naming the joint or cylinder and its range.

Differential kinematics and the paper's outer loop
    ``jacobian(q)`` (6, 5) geometric, rows (linear; angular) in {0}.
    ``rates(q, v, damping=0, locked=())``: v (6,) twist or (3,) linear velocity -> joint rates
    by the pseudo-inverse (paper eq. 15) or damped least squares; locked joints stay still.
    ``limit_rates(q_dot)`` -> (rates scaled by one factor so none exceeds its limit, factor)
    (paper steps 7-8); ``joint_step(q, v, dt)`` -> (desired joints, rates, factor).

Inverse position
    ``reachability(target, q0=None, locked=())`` -> :class:`~cosim.kinematics.ik.Reach`
    (reachable, q, error in m, blocking: the joint/cylinder limits in the way);
    ``inverse_position(...)`` -> q, or ValueError naming the blocking limits.

Interface for the multibody model (Exudyn)
    Bodies: "chassis" (frame {0}), "pitch", "column", "main", "jib", "extension" (D-H frames
    1..5) and the jib-linkage links "link_GJ" (rocker plate G-J-E; frame origin G, x towards J,
    z = z3) and "link_JK" (coupler; origin J, x towards K, z = z3).
    ``body_frames(q)``: world pose (4, 4) of every body frame.
    ``points_local[name]`` (3,) in the frame of ``point_body[name]``; ``points_world(q)``: all
    points A, B, C, M, D, E, G, H, I, J, K, O1..O4 in {0} (m).
    ``PINS``: revolute pins point -> (body, body): O1 chassis-pitch, O2 pitch-column (slew),
    O3 column-main, O4 main-jib, G main-link_GJ, J link_GJ-link_JK, K link_JK-jib;
    ``joint_axes_world(q)``: their unit axes in {0} and the extension's sliding axis (z4,
    jib-extension prismatic joint).
    ``CYLINDER_POINTS``: force elements L_AB (A-B), L_CM (C-M), L_DE (D-E), L_HI (H-I,
    extension cylinder, L_HI = d5 + const); ``cylinder_lengths_world(q)`` their lengths.
    ``linkage_state(q)``: link angles psi_GJ, psi_JK about z3 in the main-boom frame {3} and
    the cosine-law angles phi_AO1B, phi_CO3M (rad).

Linkage (the paper's Fig. 3 is lost; our mechanism, see models/harvester.toml)
    pitch: cylinder A (chassis) - B (pitch frame), cosine law about O1 (paper eq. 1);
    main: cylinder C (column) - M (main boom), cosine law about O3 (paper eq. 12, but
    depending on L_CM only); jib: cylinder D (main boom) - E (rocker plate G-J-E), triangle
    D-G-E about G, then the four-bar G-J-K-O4 (paper eqs. 2-3) turns the jib about O4. The
    paper's five-bar H-I-J-G-O3 is replaced by the triangle D-G-E; H and I name the extension
    cylinder's ends instead. The load-time check rejects a model whose cylinders leave their
    strokes or whose transmission angles come within 10 deg of a dead point over the joint
    range.
"""

from cosim.kinematics.boom import BoomKinematics
from cosim.kinematics.layout import CYLINDER_POINTS, PINS

__all__ = ["BoomKinematics", "CYLINDER_POINTS", "PINS"]
