"""Independent closed-form reference of the report's equations (tests only).

``report_*`` functions transcribe eqs. 1.7-1.10 literally for n = 3.  The
``chain_*`` functions are the same Euler-Lagrange model written for any n
(hand-derived, no Pinocchio), used for n = 1 and n = 2.
"""

import numpy as np


def report_terms(p, q, v):
    """M, C, D, g of eqs. 1.7-1.10 (n = 3), typed from the report."""
    l1, l2, _ = p.l
    r1, r2, r3 = p.a
    m1, m2, m3 = p.m
    J1, J2, J3 = p.J
    d1, d2, d3 = p.d
    g0 = p.g
    _, t1, t2, t3 = q
    _, w1, w2, w3 = v
    c1, c2, c3 = np.cos([t1, t2, t3])
    s1, s2, s3 = np.sin([t1, t2, t3])
    c12, c13, c23 = np.cos([t1 - t2, t1 - t3, t2 - t3])
    s12, s13, s23 = np.sin([t1 - t2, t1 - t3, t2 - t3])
    k1 = r1 * m1 + l1 * m2 + l1 * m3
    k2 = r2 * m2 + l2 * m3
    k3 = r3 * m3
    M = np.array([
        [p.m0 + m1 + m2 + m3, -k1 * c1, -k2 * c2, -k3 * c3],
        [-k1 * c1, J1 + m1 * r1**2 + (m2 + m3) * l1**2, l1 * k2 * c12, r3 * l1 * m3 * c13],
        [-k2 * c2, l1 * k2 * c12, J2 + m2 * r2**2 + m3 * l2**2, r3 * l2 * m3 * c23],
        [-k3 * c3, r3 * l1 * m3 * c13, r3 * l2 * m3 * c23, J3 + m3 * r3**2],
    ])
    C = np.array([
        [0, w1 * k1 * s1, w2 * k2 * s2, w3 * k3 * s3],
        [0, 0, w2 * l1 * k2 * s12, w3 * r3 * l1 * m3 * s13],
        [0, -w1 * l1 * k2 * s12, 0, w3 * r3 * l2 * m3 * s23],
        [0, -w1 * r3 * l1 * m3 * s13, -w2 * r3 * l2 * m3 * s23, 0],
    ])
    D = np.array([
        [p.d0, 0, 0, 0],
        [0, d1 + d2, -d2, 0],
        [0, -d2, d2 + d3, -d3],
        [0, 0, -d3, d3],
    ])
    g = np.array([0, -g0 * k1 * s1, -g0 * k2 * s2, -g0 * k3 * s3])
    return M, C, D, g


def chain_terms(p, q, v):
    """M, C, D, g for any n from the Lagrangian of report eqs. 1.2-1.5."""
    n = p.n_links
    th, w = np.asarray(q[1:]), np.asarray(v[1:])
    m, l, a = np.array(p.m), np.array(p.l), np.array(p.a)
    below = np.array([m[i + 1:].sum() for i in range(n)])  # mass carried beyond link i
    k = m * a + l * below  # coefficient of the cart coupling / gravity of link i
    M = np.zeros((n + 1, n + 1))
    C = np.zeros((n + 1, n + 1))
    M[0, 0] = p.m0 + m.sum()
    for i in range(n):
        M[0, i + 1] = M[i + 1, 0] = -k[i] * np.cos(th[i])
        C[0, i + 1] = k[i] * np.sin(th[i]) * w[i]
        M[i + 1, i + 1] = p.J[i] + m[i] * a[i] ** 2 + l[i] ** 2 * below[i]
        for j in range(i + 1, n):
            kij = l[i] * k[j]
            M[i + 1, j + 1] = M[j + 1, i + 1] = kij * np.cos(th[i] - th[j])
            C[i + 1, j + 1] = kij * np.sin(th[i] - th[j]) * w[j]
            C[j + 1, i + 1] = kij * np.sin(th[j] - th[i]) * w[i]
    g = np.concatenate([[0.0], -p.g * k * np.sin(th)])
    D = np.zeros((n + 1, n + 1))
    D[0, 0] = p.d0
    d = np.array(p.d)
    for i in range(n):
        D[i + 1, i + 1] += d[i]
        if i + 1 < n:
            D[i + 1, i + 1] += d[i + 1]
            D[i + 1, i + 2] = D[i + 2, i + 1] = -d[i + 1]
    return M, C, D, g


def energy(p, q, v):
    """Kinetic + potential energy from eqs. 1.2-1.4 (with U = +g sum m y: eq. 1.4 has a sign slip)."""
    n = p.n_links
    x, th = q[0], np.asarray(q[1:])
    xd, w = v[0], np.asarray(v[1:])
    T = 0.5 * p.m0 * xd**2
    U = 0.0
    px, py, vx, vy = x, 0.0, xd, 0.0  # joint position / velocity
    for i in range(n):
        cy = py + p.a[i] * np.cos(th[i])
        cvx = vx - p.a[i] * np.cos(th[i]) * w[i]
        cvy = vy - p.a[i] * np.sin(th[i]) * w[i]
        T += 0.5 * p.m[i] * (cvx**2 + cvy**2) + 0.5 * p.J[i] * w[i] ** 2
        U += p.m[i] * p.g * cy
        px, py = px - p.l[i] * np.sin(th[i]), py + p.l[i] * np.cos(th[i])
        vx, vy = vx - p.l[i] * np.cos(th[i]) * w[i], vy - p.l[i] * np.sin(th[i]) * w[i]
    return T + U
