"""Independent numpy references for the quasi-steady strip theory on twisting wings, the
composite (layered, offset) beam section and its finite elements, and the loads of a solved wing.

Each reference is written here from the source equations, not from flapjax code:

- strip theory: `004_d85614fd45cd03be.txt` eqs. 1.8-1.14 per strip (translational force at the
  Dickinson centre of pressure 0.05 + 0.82 alpha/pi of the chord from the leading edge, rotational
  force at the quarter chord, added mass at mid-chord), with the conventions of
  `flapjax.aero`: the section velocity is taken at the pitch axis x = 0, the elastic twist
  $\\theta = \\partial W/\\partial x$ tilts the chord (small angles, normal $(-\\theta, 0, 1)$) and
  its rate subtracts from the pitch rate. A force F' per unit span acting at x_cp does the
  virtual work F' W_k(x_cp) on a shape linear along the chord, so
  $Q_k = \\int \\sum_{terms} F' W_k(x_{cp})\\,dy$, independent of how the code spreads the
  force over the chord;
- composite section: transformed-section beam theory (plane sections, Euler-Bernoulli): neutral
  axis $z_{na} = \\sum E_iA_iz_i/\\sum E_iA_i$, $EI = \\sum E_i(I_i + A_i(z_i - z_{na})^2)$;
- beam FE: textbook Hermite-cubic bending and linear torsion element matrices (closed form), the
  bending-torsion mass coupling by numpy Gauss quadrature; the cantilever root
  $\\beta_1 L = 1.8751$ for a uniform composite beam;
- loads: force, moment and power as sums over the steady-state series written with numpy, the
  energy balance of a period with the angular momentum differentiated spectrally.
"""

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.linalg import eigh

import flapjax as fj
from flapjax.aero import AddedMass, Rotational, Translational
from flapjax.kinematics import FrameMotion, Harmonic, Sinusoidal, StrokeDeviationPitch
from flapjax.loads import _instant, loads, rigid_inertia, rotor_coefficients, section_motion
from flapjax.modes import beam_matrices, beam_mesh, beam_modes

RHO_AIR = 1.22
BETA1 = 1.8751040687119611  # first root of cos(b) cosh(b) = -1


# ---- wings -----------------------------------------------------------------------------------
def rod_wing():
    """A plate with a carbon rod on top near the leading edge (chordwise offset: bending and
    twist couple) and the pitch axis x = 0 at a quarter chord behind the leading edge."""
    rod = fj.Layer(name="rod", thickness=0.8e-3, youngs_modulus=100e9, density=1500.0,
                   x=0.004, shape="round", side="top")
    return fj.Wing(span=0.05, chord=0.02, thickness=0.5e-3, youngs_modulus=3e9, density=1200.0,
                   leading_edge=0.005, layers=(rod,))


def patch_wing():
    """A plate with a polyimide gauge patch on top over part of the span, centred on the chord,
    and a gauge on the patch (grid height = patch thickness)."""
    patch = fj.Layer(name="patch", thickness=60e-6, youngs_modulus=4e9, density=1420.0,
                     width=0.007, start=0.1, end=0.4, side="top")
    gauge = fj.StrainGauge(name="g", y=0.0125, length=0.0075, grid_height=60e-6)
    return fj.Wing(span=0.05, chord=0.02, thickness=0.17e-3, youngs_modulus=9.5e9,
                   density=1900.0, layers=(patch,), gauges=(gauge,))


# ---- composite section: numpy transformed-section theory --------------------------------------
def roark_j(a, b):
    """St-Venant J of an a x b rectangle (Roark table 10.1)."""
    a, b = max(a, b), min(a, b)
    r = b / a
    return a * b**3 * (1 / 3 - 0.21 * r * (1 - r**4 / 12))


def section_ref(parts):
    """parts: dicts with E, G, rho, A, I (own), J, z, x, r2 (radius of gyration squared about
    the part's centroid in the section plane), w (chordwise width)."""
    EA = sum(p["E"] * p["A"] for p in parts)
    z_na = sum(p["E"] * p["A"] * p["z"] for p in parts) / EA
    EIs = [p["E"] * (p["I"] + p["A"] * (p["z"] - z_na) ** 2) for p in parts]
    EI = sum(EIs)
    x_ea = sum(e * p["x"] for e, p in zip(EIs, parts, strict=True)) / EI
    mu = sum(p["rho"] * p["A"] for p in parts)
    x_cg = sum(p["rho"] * p["A"] * p["x"] for p in parts) / mu
    I_ea = sum(p["rho"] * p["A"] * (p["r2"] + (p["x"] - x_ea) ** 2 + (p["z"] - z_na) ** 2)
               for p in parts)
    GJ = sum(p["G"] * p["J"] for p in parts)
    return dict(z_na=z_na, EI=EI, x_ea=x_ea, mass_per_length=mu, x_cg=x_cg,
                polar_moment=I_ea, GJ=GJ)


def plate_part(c, t, E, rho, x, nu=0.3):
    return dict(E=E, G=E / (2 * (1 + nu)), rho=rho, A=c * t, I=c * t**3 / 12, J=roark_j(c, t),
                z=0.0, x=x, r2=(c**2 + t**2) / 12, w=c)


def rect_part(w, h, E, rho, x, z, nu=0.3):
    return dict(E=E, G=E / (2 * (1 + nu)), rho=rho, A=w * h, I=w * h**3 / 12, J=roark_j(w, h),
                z=z, x=x, r2=(w**2 + h**2) / 12, w=w)


def rod_part(d, E, rho, x, z, nu=0.3):
    return dict(E=E, G=E / (2 * (1 + nu)), rho=rho, A=np.pi * d**2 / 4, I=np.pi * d**4 / 64,
                J=np.pi * d**4 / 32, z=z, x=x, r2=d**2 / 8, w=d)


KEYS = ("z_na", "EI", "x_ea", "mass_per_length", "x_cg", "polar_moment", "GJ")


def test_composite_section_of_an_offset_rod():
    t = 0.5e-3
    ref = section_ref([plate_part(0.02, t, 3e9, 1200.0, x=-0.005),
                       rod_part(0.8e-3, 100e9, 1500.0, x=0.004, z=(t + 0.8e-3) / 2)])
    sec = rod_wing().section(jnp.array([0.3]))
    for k in KEYS:
        np.testing.assert_allclose(float(getattr(sec, k)[0]), ref[k], rtol=1e-12, err_msg=k)
    # the stiff rod lifts the neutral axis above the plate and pulls the elastic axis forward
    assert ref["z_na"] > t / 2 and -0.005 < ref["x_ea"] < 0.004


def test_composite_section_under_and_beside_a_gauge_patch():
    t, h = 0.17e-3, 60e-6
    plate = plate_part(0.02, t, 9.5e9, 1900.0, x=0.0)
    ref_in = section_ref([plate, rect_part(0.007, h, 4e9, 1420.0, x=0.0, z=(t + h) / 2)])
    ref_out = section_ref([plate])
    sec = patch_wing().section(jnp.array([0.25, 0.7]))
    for k in KEYS:
        np.testing.assert_allclose(np.asarray(getattr(sec, k)),
                                   [ref_in[k], ref_out[k]], rtol=1e-12, atol=1e-300, err_msg=k)
    assert ref_in["z_na"] > 1e-6  # the patch lifts the neutral axis (by 7.4 um)


# ---- beam finite elements: numpy assembly -----------------------------------------------------
def bending_element(EI, mu, h):
    """Textbook Hermite-cubic Euler-Bernoulli element (w_a, w'_a, w_b, w'_b)."""
    K = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h**2, -6 * h, 2 * h**2],
                              [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h**2, -6 * h, 4 * h**2]])
    M = mu * h / 420 * np.array([[156, 22 * h, 54, -13 * h],
                                 [22 * h, 4 * h**2, 13 * h, -3 * h**2],
                                 [54, 13 * h, 156, -22 * h],
                                 [-13 * h, -3 * h**2, -22 * h, 4 * h**2]])
    return K, M


def hermite_numpy(xi, h):
    return np.array([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3),
                     3 * xi**2 - 2 * xi**3, h * (-(xi**2) + xi**3)])


def numpy_beam(nodes_m, props):
    """K, M of the clamped bending-torsion beam, DOFs (w, w', theta) per node, root removed.
    `props(ymid)` gives the (uniform per element) section dict of `section_ref`."""
    ne = len(nodes_m) - 1
    n = 3 * (ne + 1)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    xg, wg = np.polynomial.legendre.leggauss(6)
    xi, wi = (xg + 1) / 2, wg / 2
    for e in range(ne):
        h = nodes_m[e + 1] - nodes_m[e]
        p = props(0.5 * (nodes_m[e] + nodes_m[e + 1]))
        kb, mb = bending_element(p["EI"], p["mass_per_length"], h)
        kt = p["GJ"] / h * np.array([[1, -1], [-1, 1]])
        mt = p["polar_moment"] * h / 6 * np.array([[2, 1], [1, 2]])
        Nw = hermite_numpy(xi, h)  # (4, G)
        Nt = np.array([1 - xi, xi])
        mc = p["mass_per_length"] * (p["x_cg"] - p["x_ea"]) * h * (Nw * wi) @ Nt.T  # (4, 2)
        wd = [3 * e, 3 * e + 1, 3 * e + 3, 3 * e + 4]
        td = [3 * e + 2, 3 * e + 5]
        K[np.ix_(wd, wd)] += kb
        M[np.ix_(wd, wd)] += mb
        K[np.ix_(td, td)] += kt
        M[np.ix_(td, td)] += mt
        M[np.ix_(wd, td)] += mc
        M[np.ix_(td, wd)] += mc.T
    return K[3:, 3:], M[3:, 3:]


def patch_props(wing):
    t, h = 0.17e-3, 60e-6
    plate = plate_part(0.02, t, 9.5e9, 1900.0, x=0.0)
    inside = section_ref([plate, rect_part(0.007, h, 4e9, 1420.0, x=0.0, z=(t + h) / 2)])
    outside = section_ref([plate])
    L = float(wing.span)
    return lambda y: inside if 0.1 * L < y < 0.4 * L else outside


def rod_props():
    t = 0.5e-3
    ref = section_ref([plate_part(0.02, t, 3e9, 1200.0, x=-0.005),
                       rod_part(0.8e-3, 100e9, 1500.0, x=0.004, z=(t + 0.8e-3) / 2)])
    return lambda y: ref


@pytest.mark.parametrize("which", ["rod", "patch"])
def test_beam_matrices_match_a_numpy_assembly(which):
    wing = rod_wing() if which == "rod" else patch_wing()
    props = rod_props() if which == "rod" else patch_props(wing)
    nodes = beam_mesh(wing, 8) * float(wing.span)
    Kr, Mr = numpy_beam(nodes, props)
    K, M = (np.asarray(a) for a in beam_matrices(wing, elements=8))
    np.testing.assert_allclose(K, Kr, rtol=1e-10, atol=1e-10 * np.abs(Kr).max())
    np.testing.assert_allclose(M, Mr, rtol=1e-10, atol=1e-10 * np.abs(Mr).max())


@pytest.fixture(scope="session")
def patch_modes():
    return beam_modes(patch_wing(), count=3, elements=10)


def test_patch_wing_frequencies_strain_against_numpy_fe(patch_modes):
    """Frequencies of the patched wing (bending and torsion uncoupled: the patch is centred)
    from the numpy FE of the same mesh, and the modal strain of the first bending mode at the
    gauge on the patch: $\\varepsilon = -(z_g - z_{na}) \\langle w'' \\rangle$ with the grid at
    $z_g = t/2 + h_g$ (DESIGN.md, Outputs)."""
    wing = patch_wing()
    L = float(wing.span)
    nodes = beam_mesh(wing, 10) * L
    K, M = numpy_beam(nodes, patch_props(wing))
    lam, V = eigh(K, M)
    np.testing.assert_allclose(np.asarray(patch_modes.natural_frequency), np.sqrt(lam[:3]),
                               rtol=1e-9)
    # first mode is bending: curvature averaged over the gauge grid (nodes at the grid ends)
    v = np.concatenate([np.zeros(3), V[:, 0]])
    xg, wg = np.polynomial.legendre.leggauss(4)
    y1, y2 = 0.0125 - 0.0075 / 2, 0.0125 + 0.0075 / 2
    total = 0.0
    for e in range(len(nodes) - 1):
        a, b = nodes[e], nodes[e + 1]
        if a < y1 - 1e-12 or b > y2 + 1e-12:
            continue
        h = b - a
        xi = (xg + 1) / 2
        d2 = np.array([-6 + 12 * xi, h * (-4 + 6 * xi), 6 - 12 * xi, h * (-2 + 6 * xi)]) / h**2
        de = v[[3 * e, 3 * e + 1, 3 * e + 3, 3 * e + 4]]
        total += np.sum(wg / 2 * h * (de @ d2))
    ins = patch_props(wing)(0.01)
    zg = 0.17e-3 / 2 + 60e-6
    eps = -(zg - ins["z_na"]) * total / 0.0075
    sgn = np.sign(v[-3])  # flapjax: tip deflection positive
    np.testing.assert_allclose(float(patch_modes.gauge_strain[0, 0]), sgn * eps, rtol=1e-9)


def test_uniform_composite_cantilever_frequency():
    """A membrane layer over the whole plate: uniform composite section, first bending
    frequency $\\omega_1 = \\beta_1^2\\sqrt{EI/(\\mu L^4)}$ with EI, mu of the transformed
    section (Hermite elements converge as h^4: 20 elements give 1e-8)."""
    t, h, L = 0.3e-3, 0.1e-3, 0.06
    film = fj.Layer(name="film", thickness=h, youngs_modulus=2e9, density=1400.0, side="bottom")
    wing = fj.Wing(span=L, chord=0.02, thickness=t, youngs_modulus=70e9, density=2700.0,
                   layers=(film,))
    ref = section_ref([plate_part(0.02, t, 70e9, 2700.0, 0.0),
                       rect_part(0.02, h, 2e9, 1400.0, 0.0, -(t + h) / 2)])
    md = beam_modes(wing, count=1, elements=20)
    w1 = BETA1**2 * np.sqrt(ref["EI"] / (ref["mass_per_length"] * L**4))
    np.testing.assert_allclose(float(md.natural_frequency[0]), w1, rtol=1e-7)


# ---- quasi-steady strip theory on a twisting wing: numpy ---------------------------------------
def cl_ref(a):  # 004_...txt eq. 1.10, alpha in degrees
    d = np.rad2deg(a)
    return 0.225 + 1.58 * np.sin(np.deg2rad(2.13 * d - 7.2))


def cd_ref(a):  # 004_...txt eq. 1.11
    d = np.rad2deg(a)
    return 1.92 - 1.55 * np.cos(np.deg2rad(2.04 * d - 9.82))


def strip_reference(md, motion, q, qd, rho, two_way=True, terms=("trans", "rot", "am")):
    """Per-point strip forces of eqs. 1.8-1.14 and their virtual work (module docstring).

    Returns Q (n,), force in wing axes (3,), moment about the origin (3,), aero power, and the
    added-mass matrix (n, n)."""
    x, y, area = (np.asarray(v) for v in (md.x, md.y, md.area))
    W, Wx = np.asarray(md.shape), np.asarray(md.shape_dx)
    c, le = np.asarray(md.chord), np.asarray(md.leading_edge)
    om, omd = np.asarray(motion.omega), np.asarray(motion.omega_dot)
    v0, a0 = np.asarray(motion.velocity), np.asarray(motion.acceleration)
    q, qd = np.asarray(q), np.asarray(qd)
    dy = area / c  # spanwise weight of each point (the chord points of a strip share the strip)
    W_at = lambda xp: W + (xp - x) * Wx  # noqa: E731  (shapes are linear along the chord)
    r0 = np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=1)  # pitch-axis point x = 0
    v = v0 + np.cross(om, r0)  # rigid velocity of the pitch axis, wing axes
    vx, vz = v[:, 0], v[:, 2]
    theta = q @ Wx if two_way else np.zeros_like(y)
    if two_way:
        vz = vz + qd @ W_at(0.0) - theta * vx  # elastic normal velocity, chord tilted by twist
    pitch_rate = om[1] - (qd @ Wx if two_way else 0.0)
    U = np.hypot(vx, vz)
    alpha = np.arctan2(np.abs(vz), np.abs(vx))
    forces = []  # (F' [N/m], x_cp [m])
    if "trans" in terms:
        F = -np.sign(vz) * 0.5 * rho * c * U**2 * np.hypot(cl_ref(alpha), cd_ref(alpha))
        forces.append((F, le - (0.05 + 0.82 * alpha / np.pi) * c))  # Dickinson et al. 1999
    if "rot" in terms:
        x0 = le / c  # pitch axis (x = 0) from the leading edge, fraction of the chord
        forces.append((-np.pi * (0.75 - x0) * rho * U * c**2 * pitch_rate, le - 0.25 * c))
    xm = le - c / 2
    if "am" in terms:
        rm = np.stack([xm, y, np.zeros_like(y)], axis=1)
        acc = a0 + np.cross(omd, rm) + np.cross(om, np.cross(om, rm))
        forces.append((-rho * np.pi / 4 * c**2 * acc[:, 2], xm))
    Q = sum((dy * F) @ W_at(xp).T for F, xp in forces)
    Fz = sum(np.sum(dy * F) for F, _ in forces)
    Fx = -sum(np.sum(dy * F * theta) for F, _ in forces)  # normal (-theta, 0, 1)
    # moment of F' n at (x_cp, y, 0): r x n = (y, -x_cp, y theta)
    Mw = sum(np.array([np.sum(dy * F * y), -np.sum(dy * F * xp), np.sum(dy * F * y * theta)])
             for F, xp in forces)

    def un(xp):  # normal velocity of the point (xp, y): rigid + elastic (loads convention)
        return om[0] * y - om[1] * xp + v0[2] + (qd @ W_at(xp) if two_way else 0.0)

    P = -sum(np.sum(dy * F * un(xp)) for F, xp in forces)
    Wm = W_at(xm)
    Ma = rho * (Wm * (dy * np.pi / 4 * c**2)) @ Wm.T if "am" in terms else None
    return dict(Q=Q, force=np.array([Fx, 0.0, Fz]), moment=Mw, power=P, added_mass=Ma)


@pytest.fixture(scope="session")
def twisting_modes():
    """Coupled bending-twist beam modes of `rod_wing` (3 modes, 6 elements)."""
    return beam_modes(rod_wing(), count=3, elements=6, damping_ratio=0.02)


MOTIONS = {
    # flapping with pitch rate and a yaw rate, origin translating and accelerating
    "general": FrameMotion(omega=jnp.array([31.0, -12.0, 7.0]),
                           omega_dot=jnp.array([-900.0, 400.0, 150.0]),
                           velocity=jnp.array([0.4, 0.1, -0.3]),
                           acceleration=jnp.array([5.0, -2.0, 30.0])),
    # a revolving, pitched rotor blade: chordwise flow dominates (low angle of attack)
    "revolving": FrameMotion(omega=jnp.array([2.0, 3.0, -60.0]),
                             omega_dot=jnp.array([50.0, -30.0, 5.0]),
                             velocity=jnp.array([0.0, 0.0, 0.5]),
                             acceleration=jnp.zeros(3)),
}


@pytest.mark.parametrize("coupling", ["two-way", "one-way"])
@pytest.mark.parametrize("which", list(MOTIONS))
def test_quasi_steady_on_a_twisting_wing_matches_numpy_strip_theory(twisting_modes, which,
                                                                    coupling):
    md = twisting_modes
    assert float(jnp.max(jnp.abs(md.shape_dx))) > 0  # the modes twist
    q = jnp.array([2e-3, -1.5e-3, 1e-3])  # kg^1/2: tip twist of a few degrees
    qd = jnp.array([0.4, 0.3, -0.5])
    mo = MOTIONS[which]
    qs = fj.QuasiSteady(density=RHO_AIR, coupling=coupling)
    ref = strip_reference(md, mo, q, qd, RHO_AIR, two_way=coupling == "two-way")
    twist = np.asarray(q @ md.shape_dx)
    assert np.max(np.abs(twist)) > 0.02  # rad: the twist moves the angle of attack
    np.testing.assert_allclose(np.asarray(qs.modal_force(md, mo, q, qd)), ref["Q"], rtol=1e-11,
                               atol=1e-12 * np.abs(ref["Q"]).max())
    p = np.asarray(qs.pressure(md, mo, q, qd))
    area, x, y = np.asarray(md.area), np.asarray(md.x), np.asarray(md.y)
    np.testing.assert_allclose(np.sum(area * p), ref["force"][2], rtol=1e-11)
    np.testing.assert_allclose(-np.sum(area * p * x), ref["moment"][1], rtol=1e-11)
    np.testing.assert_allclose(np.sum(area * p * y), ref["moment"][0], rtol=1e-11)
    if coupling == "two-way":
        np.testing.assert_allclose(np.asarray(qs.added_mass_matrix(md)), ref["added_mass"],
                                   rtol=1e-11)
        np.testing.assert_allclose(-np.sum(area * p * twist), ref["force"][0], rtol=1e-10)


@pytest.mark.parametrize("term", ["trans", "rot", "am"])
def test_each_strip_term_separately(twisting_modes, term):
    """Each term alone, so that an error in one cannot hide behind another."""
    md = twisting_modes
    q, qd = jnp.array([2e-3, -1.5e-3, 1e-3]), jnp.array([0.4, 0.3, -0.5])
    cls = {"trans": Translational, "rot": Rotational, "am": AddedMass}[term]
    qs = fj.QuasiSteady(density=RHO_AIR, terms=(cls(),))
    for mo in MOTIONS.values():
        ref = strip_reference(md, mo, q, qd, RHO_AIR, terms=(term,))
        Q = np.asarray(qs.modal_force(md, mo, q, qd))
        np.testing.assert_allclose(Q, ref["Q"], rtol=1e-11, atol=1e-12 * np.abs(ref["Q"]).max())


def test_loads_instant_matches_numpy_strip_theory(twisting_modes):
    """`loads` (force, moment, aerodynamic power) of a twisting wing at a few instants of a
    pitching stroke, against the numpy strip theory of the same state."""
    kin = StrokeDeviationPitch(frequency=20.0, stroke=Harmonic(np.deg2rad(50)),
                               pitch=Harmonic(np.deg2rad(35), cosine=True, offset=0.2))
    model = fj.FlappingWing(twisting_modes, kin, fj.QuasiSteady(density=RHO_AIR))
    q, qd = jnp.array([2e-3, -1.5e-3, 1e-3]), jnp.array([0.4, 0.3, -0.5])
    z = jnp.concatenate([q, qd])
    for t in (0.004, 0.011, 0.0437):
        mo = kin.motion(jnp.asarray(t))
        ref = strip_reference(twisting_modes, mo, q, qd, RHO_AIR)
        out = _instant(model, jnp.asarray(t), z, jnp.zeros(6), 0.0)
        R = np.asarray(kin.rotation(jnp.asarray(t)))
        np.testing.assert_allclose(np.asarray(out["force_wing"]), ref["force"], rtol=1e-10,
                                   atol=1e-12 * np.abs(ref["force"]).max())
        np.testing.assert_allclose(np.asarray(out["force"]), R @ ref["force"], rtol=1e-10,
                                   atol=1e-12 * np.abs(ref["force"]).max())
        np.testing.assert_allclose(np.asarray(out["moment"]), R @ ref["moment"], rtol=1e-10,
                                   atol=1e-12 * np.abs(ref["moment"]).max())
        np.testing.assert_allclose(float(out["aero_power"]), ref["power"], rtol=1e-10)


# ---- loads over a steady-state series: numpy --------------------------------------------------
def spectral_derivative(f, T):
    """d/dt of a periodic series sampled at t_j = j T / N (FFT)."""
    N = f.shape[0]
    k = np.fft.fftfreq(N, d=T / N) * 2 * np.pi
    return np.real(np.fft.ifft(1j * k[:, None] * np.fft.fft(f, axis=0), axis=0))


@pytest.fixture(scope="session")
def twisting_steady(twisting_modes):
    """Steady flapping (45 deg, 25 Hz, single axis) of the twisting rod wing in quasi-steady air
    (translational + rotational terms, two-way)."""
    model = fj.FlappingWing(twisting_modes, Sinusoidal(frequency=25.0, amplitude=np.deg2rad(45)),
                            fj.QuasiSteady(density=RHO_AIR, terms=(Translational(),
                                                                   Rotational())))
    return fj.steady_state(model, steps_per_period=128)


def test_loads_series_and_energy_balance_against_numpy(twisting_steady):
    """Force, moment and power of every sample from the numpy strip theory; the mean input
    power from the drive torque $\\tau = \\dot H_x - M_{aero}$ with $H_x = \\dot\\alpha(I_{xx} +
    q\\cdot q) + S^{(y)}\\cdot\\dot q$ differentiated spectrally, against the mean aerodynamic
    plus damping power (loads docstring: $\\dot E = P_{in} - P_{aero} - P_{damp}$)."""
    sol = twisting_steady
    assert int(sol.status) == 0
    model, md = sol.model, sol.model.modes
    wing = rod_wing()
    out = loads(sol, wing=wing)
    t, z = np.asarray(sol.t), np.asarray(sol.z)
    n = md.count
    T = float(model.period)
    kin = model.kinematics
    refs = [strip_reference(md, kin.motion(jnp.asarray(ti)), zi[:n], zi[n:], RHO_AIR,
                            terms=("trans", "rot")) for ti, zi in zip(t, z, strict=True)]
    F = np.array([r["force"] for r in refs])
    R = np.asarray(jnp.stack([kin.rotation(jnp.asarray(ti)) for ti in t]))
    FI = np.einsum("nij,nj->ni", R, F)
    scale = np.abs(F).max()
    np.testing.assert_allclose(out["force_wing"], F, rtol=1e-9, atol=1e-11 * scale)
    np.testing.assert_allclose(out["force"], FI, rtol=1e-9, atol=1e-11 * scale)
    np.testing.assert_allclose(out["mean"]["force"], FI.mean(axis=0), atol=1e-11 * scale)
    P_aero = np.array([r["power"] for r in refs])
    np.testing.assert_allclose(out["aero_power"], P_aero, rtol=1e-9,
                               atol=1e-11 * np.abs(P_aero).max())
    qd = z[:, n:]
    zeta, wn = np.asarray(md.damping_ratio), np.asarray(md.natural_frequency)
    P_damp = np.sum(2 * zeta * wn * qd**2, axis=1)
    np.testing.assert_allclose(out["damping_power"], P_damp, rtol=1e-12)
    # drive torque from the angular momentum, with I_xx = mu L^3 / 3 of the uniform section
    mu = rod_props()(0.0)["mass_per_length"]
    ixx = mu * 0.05**3 / 3
    np.testing.assert_allclose(float(rigid_inertia(wing)), ixx, rtol=1e-12)
    A, w = 45 * np.pi / 180, 2 * np.pi * 25.0
    ad = A * w * np.cos(w * t)
    H = ad * (ixx + np.sum(z[:, :n] ** 2, axis=1)) + z[:, n:] @ np.asarray(md.mass_moment_y)
    M_aero = np.array([r["moment"][0] for r in refs])
    tau = spectral_derivative(H[:, None], T)[:, 0] - M_aero
    np.testing.assert_allclose(out["root_torque"], tau, rtol=0, atol=2e-3 * np.abs(tau).max())
    P_in = np.mean(tau * ad)
    assert P_aero.mean() > 0 and P_damp.mean() > 0
    np.testing.assert_allclose(P_in, P_aero.mean() + P_damp.mean(), rtol=2e-4)
    np.testing.assert_allclose(out["mean"]["input_power"], P_in, rtol=2e-4)


def test_section_motion_against_numpy(twisting_steady):
    """Flapping of a section = stroke + arctan(W(0, y_s)/y_s), feathering = the angle of the
    deformed chord line arctan W_x(y_s) (`003_...txt` sect. 4), the shapes interpolated
    linearly between the quadrature stations; the
    amplitude and lead of the fundamental by a numpy DFT."""
    sol = twisting_steady
    md = sol.model.modes
    n = md.count
    x, y = np.asarray(md.x), np.asarray(md.y)
    W, Wx = np.asarray(md.shape), np.asarray(md.shape_dx)
    ys = 0.04
    # the two chord points of the stations either side of ys
    st = np.unique(np.round(y, 12))
    i = np.searchsorted(st, ys)
    ya, yb = st[i - 1], st[i]
    ja, jb = np.argmin(np.abs(y - ya)), np.argmin(np.abs(y - yb))
    f = (ys - ya) / (yb - ya)
    w0 = (1 - f) * (W[:, ja] - x[ja] * Wx[:, ja]) + f * (W[:, jb] - x[jb] * Wx[:, jb])
    tw = (1 - f) * Wx[:, ja] + f * Wx[:, jb]
    t, q = np.asarray(sol.t), np.asarray(sol.z)[:, :n]
    flap = np.deg2rad(45) * np.sin(2 * np.pi * 25.0 * t) + np.arctan(q @ w0 / ys)
    feather = np.arctan(q @ tw)
    sm = section_motion(sol, ys)
    np.testing.assert_allclose(sm["flapping"], flap, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(sm["feathering"], feather, rtol=1e-10, atol=1e-14)
    c1f, c1t = (2 * np.fft.fft(s)[1] / len(s) for s in (flap, feather))
    np.testing.assert_allclose(sm["flapping_amplitude_deg"], np.rad2deg(abs(c1f)), rtol=1e-10)
    np.testing.assert_allclose(sm["feathering_amplitude_deg"], np.rad2deg(abs(c1t)), rtol=1e-10)
    lead = np.rad2deg(np.angle(c1t / c1f))
    np.testing.assert_allclose(sm["feathering_lead_deg"], lead, atol=1e-8)
    assert sm["feathering_amplitude_deg"] > 0.5  # the wing twists by more than half a degree


def test_rotor_coefficients_against_eqs_3_5():
    """`002_...txt` eqs. 3-5 by hand: U = 2 f Phi R = 2 * 12 * (pi/3) * 0.15 = 3.7699 m/s,
    q S = 1/2 * 1.2 * U^2 * 0.008 = 0.068218 N; C_l = 0.05/qS = 0.73294,
    C_d = -0.02/qS = -0.29317 (thrust), P_f = C_l/(C_l - C_d) = 5/7, S_P = 0.05/2.5."""
    out = rotor_coefficients(0.05, -0.02, density=1.2, area=0.008, frequency=12.0,
                             stroke_amplitude=np.pi / 3, radius=0.15, input_power=2.5)
    np.testing.assert_allclose(out["U_ref"], 3.7699111843077517, rtol=1e-14)
    np.testing.assert_allclose(out["C_l"], 0.05 / (0.6 * 3.7699111843077517**2 * 0.008),
                               rtol=1e-14)
    np.testing.assert_allclose(out["C_l"], 0.73294, rtol=2e-5)
    np.testing.assert_allclose(out["C_d"], -0.29317, rtol=2e-5)
    np.testing.assert_allclose(out["P_f"], 5 / 7, rtol=1e-14)
    np.testing.assert_allclose(out["S_P"], 0.02, rtol=1e-14)


# ---- modal equations: inertial loads from cross products --------------------------------------
def test_modal_acceleration_against_cross_products(twisting_modes):
    """In vacuum, $\\ddot q_k = -2\\zeta_k\\omega_k\\dot q_k - (\\omega_k^2 - \\Omega_x^2 -
    \\Omega_y^2)q_k - \\int\\phi_k a_z\\,dm$ with $a_z$ the z acceleration of the rigid point
    $r = (x, y, 0)$: $[a_0 + \\dot\\Omega\\times r + \\Omega\\times(\\Omega\\times r)]_z$, linear in
    x and y, so $\\int\\phi_k a_z dm = a_z(e_0) S^{(0)}_k + a_z'(e_x) S^{(x)}_k + a_z'(e_y)
    S^{(y)}_k$ (DESIGN.md, Modal equations; `004_...txt` eq. 3.55 for the gyroscopic part).
    The centrifugal softening $(\\Omega_x^2 + \\Omega_y^2)W$ is the z part of
    $\\Omega\\times(\\Omega\\times W e_z)$."""
    md = twisting_modes
    q, qd = np.array([2e-3, -1.5e-3, 1e-3]), np.array([0.4, 0.3, -0.5])
    for mo in MOTIONS.values():
        om, omd = np.asarray(mo.omega), np.asarray(mo.omega_dot)
        a0 = np.asarray(mo.acceleration)

        def az(r, om=om, omd=omd):  # z acceleration of a rigid point r, less the origin's
            return (np.cross(omd, r) + np.cross(om, np.cross(om, r)))[2]

        ex, ey, ez = np.eye(3)
        load = (a0[2] * np.asarray(md.mass_moment_0) + az(ex) * np.asarray(md.mass_moment_x)
                + az(ey) * np.asarray(md.mass_moment_y))
        soft = -az(ez)  # Omega x (Omega x e_z) has z part -(Omega_x^2 + Omega_y^2)
        wn, zeta = np.asarray(md.natural_frequency), np.asarray(md.damping_ratio)
        ref = -2 * zeta * wn * qd - (wn**2 - soft) * q - load
        model = fj.FlappingWing(md, Sinusoidal(frequency=10.0, amplitude=0.5), fj.Vacuum())
        acc = model.reduced()._acceleration(mo, jnp.asarray(q), jnp.asarray(qd))
        np.testing.assert_allclose(np.asarray(acc), ref, rtol=1e-12)


def test_root_torque_is_the_rate_of_angular_momentum(twisting_modes):
    """Drive torque of single-axis flapping at an instant with a given (q, q', q''):
    $\\tau = dH_x/dt - M_{aero,x}$ with $H_x = \\dot\\alpha(I_{xx} + \\int W^2 dm) + \\int yW'\\,dm
    = \\dot\\alpha(I_{xx} + q\\cdot q) + S^{(y)}\\cdot\\dot q$ (mass-normalised modes), the time
    derivative taken by central differences along q(t) = q + q' s + q'' s^2/2 (loads docstring)."""
    md = twisting_modes
    kin = Sinusoidal(frequency=25.0, amplitude=np.deg2rad(45))
    model = fj.FlappingWing(md, kin, fj.QuasiSteady(density=RHO_AIR,
                                                    terms=(Translational(), Rotational())))
    q, qd, qdd = np.array([0.02, -0.01, 0.005]), np.array([3.0, 2.0, -4.0]), np.array(
        [900.0, -400.0, 700.0])
    sy = np.asarray(md.mass_moment_y)
    for t0, ixx in ((0.004, 0.0), (0.013, 3e-7)):
        def H(s, t0=t0, ixx=ixx):
            qs, qds = q + qd * s + qdd * s**2 / 2, qd + qdd * s
            ad = float(kin.motion(jnp.asarray(t0 + s)).omega[0])
            return ad * (ixx + qs @ qs) + sy @ qds

        e = 1e-6
        hdot = (H(e) - H(-e)) / (2 * e)
        mo = kin.motion(jnp.asarray(t0))
        m_aero = strip_reference(md, mo, q, qd, RHO_AIR, terms=("trans", "rot"))["moment"][0]
        out = _instant(model, jnp.asarray(t0), jnp.asarray(np.r_[q, qd]),
                       jnp.asarray(np.r_[qd, qdd]), ixx)
        np.testing.assert_allclose(float(out["root_torque"]), hdot - m_aero, rtol=1e-6)
        np.testing.assert_allclose(float(out["input_power"]),
                                   (hdot - m_aero) * float(mo.omega[0]), rtol=1e-6)
