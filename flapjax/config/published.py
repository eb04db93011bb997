"""Published wings and experiments of the source documents as config data.

Each `*_config` function returns a plain config dict (the TOML schema of `flapjax.config`), with
its sources and assumptions in the docstring; `CONFIGS` names them for the command line.
`flapjax.presets` turns them into ready models.
"""

from __future__ import annotations

import copy

from ..errors import InputError

SCHWAB2019_PAPER = {
    # Table 3 of 000_458aeb0ddcb5d5c1.txt, in-air, 10 Hz, 45 deg, peak-to-peak microstrain.
    "one-way": {1: 351.0, 3: 111.0},
    "two-way": {1: 350.0, 3: 69.0},
    "experiment": {1: 305.0, 3: 64.5},
}


#: Table 1 of `000_...txt`: the strain gauge (polyimide carrier) on the paper wing.
SCHWAB2019_GAUGE = {"length": 5.65e-3, "width": 6.35e-3, "thickness": 0.13e-3,
                    "youngs_modulus": 2.5e9}
#: polyimide density [kg/m^3] (not in the paper; the value of the film in `002_...txt` sect. 2.1).
POLYIMIDE_DENSITY = 1420.0


def schwab2019_config(medium: str = "air", coupling: str = "two-way",
                      structure: str = "cantilever", patch: str = "mid") -> dict:
    """Config dict of the paper wing of Schwab, Reid & Jankauski (2019), `000_...txt`.

    Sources and assumptions:

    - Wing (Table 1): free length 5 cm, width 2 cm, thickness 0.17 mm, E = 9.5 GPa.
    - Mass: Table 1 gives the *total* mass 0.21 g. We take it as the mass of the free part
      (with the gauge). Check: 0.21 g over 5 x 2 cm of 0.17 mm card is 1235 kg/m^3, and with it
      the analytic cantilever gives w1 = 30.5 Hz, between the FEA 31.5 Hz and the measured
      30.23 Hz; the clamped part of the card is therefore not in the 0.21 g, or is small.
    - Natural frequency and damping (Table 2): w1 = 29.06 Hz, zeta1 = 1.29 % in air;
      30.23 Hz, 0.89 % in vacuum. One mode, as in the paper. The measured w1 already contains
      the gauge's local stiffening and, in air, the added mass.
    - Gauge: "near the wing base" (the paper gives no position). Assumed: the gauge backing
      (L_g = 5.65 mm, Table 1) starts at the clamp, so its centre is at y = 2.825 mm from the
      clamped root and the strain is averaged over the full 5.65 mm. The gauge's stiffening of the
      section (t_g = 0.13 mm, E_g = 2.5 GPa) is *not* modelled in the modal strain: plain
      section, t/2 x curvature; the stiffened section would move the neutral axis and lower the
      curvature under the gauge (the structure issue adds composite sections).
    - Root offset: the paper's frame (Fig. 1) puts the rotation axis at the clamp; we take
      root_offset = 0 (the wing root on the flapping axis).
    - Kinematics: A = 45 deg, f = 10 Hz, sinusoidal (section "Rotation Stage").
    - `structure="beam"`: beam finite elements (40 elements, `flapjax.beam_modes`) with the
      gauge as a bonded patch (Table 1: 5.65 x 6.35 mm, 0.13 mm, E = 2.5 GPa; density 1420
      kg/m^3 of polyimide, assumed), centred on the chord from the clamp, on the top surface;
      the grid on the bonded surface (`grid_height = 0`). The card's density is the 0.21 g less
      the patch's 6.6 mg over the 5 x 2 cm x 0.17 mm plate (1204 kg/m^3). The FE first natural
      frequency is then 33.5 Hz (the paper's ABAQUS model: 31.5 Hz); the measured Table 2 value
      replaces it for the dynamics, as in the paper (the plain plate gives 30.5 Hz). Beam
      theory spreads the patch over the whole section (plane sections across the chord), which
      overstates its stiffening of the 20 mm plate by a 6.35 mm patch. The patch moves the
      neutral axis up by
      9 um and stiffens the section by 60 %, which lowers the modal strain at the gauge.
    - `structure="plate"`: flat-shell plate modes (`flapjax.modes.plate`, 24 x 8 elements,
      mesh lines on the patch's edges, clamped root edge) with the gauge patch as a laminate
      region of the elements it covers, the card and patch as for the beam. The gauge reads the
      plate's membrane plus bending strain averaged over the grid. The measured Table 2 value
      replaces f1 for the dynamics, as for the beam.
    - `patch` (plate only): where the patch's layer sits in the laminate.
      - `"mid"` (default): at the card's mid-plane, so the patch adds its own bending stiffness
        $E_g t_g^3/12$ and its mass but not its offset. The paper says its FE model includes the
        gauge ("locally stiffens the wing in a way that cannot be neglected"), and its numbers
        say that gauge stiffened the wing little: the plain plate fits them as well (31.7 Hz,
        355 / 351 microstrain). The mid-plane patch is the representation that both includes
        the gauge and fits its numbers (inferred; the text does not say how the gauge was
        modelled): f1 = 31.9 Hz against its ABAQUS 31.5 Hz, and a Table 3 1w strain of
        344 / 340 microstrain (two-way / one-way) against its theory's 350 / 351 (which used
        the FE mode) and the measured 305 (3w: 103 / 153 against 69 / 111 and 64.5; the 3w
        sits on the resonance at 3 x 10 Hz).
      - `"top"`: bonded on the top surface as Table 1 describes it physically. The offset
        patch (its own A, B, D: the neutral surface moves under the patch) stiffens the root:
        f1 = 34.1 Hz, and the modal strain under the gauge halves (Table 3 1w 191 / 188), far
        from both the paper's theory and the measurement. Presets `schwab2019-*-plate-bonded`.
      - The plain plate (no patch) gives 31.7 Hz.
    - Aerodynamics: C = 3.0, rho_f = 1.22 kg/m^3 in air and 0 in vacuum (section "Model-Theory
      Comparison"; the chamber at 500 mTorr has 0.05 % of ambient density, neglected).
    """
    if medium not in ("air", "vacuum"):
        raise InputError(f"medium must be 'air' or 'vacuum', got {medium!r}")
    if coupling not in ("two-way", "one-way"):
        raise InputError(f"coupling must be 'two-way' or 'one-way', got {coupling!r}")
    if structure not in ("cantilever", "beam", "plate"):
        raise InputError(
            f"structure must be 'cantilever', 'beam' or 'plate', got {structure!r}")
    if patch not in ("mid", "top"):
        raise InputError(f"patch must be 'mid' or 'top', got {patch!r}")
    air = medium == "air"
    cfg = {
        "wing": {
            "span": 0.05,
            "chord": 0.02,
            "thickness": 0.17e-3,
            "youngs_modulus": 9.5e9,
            "mass": 0.21e-3,
            "root_offset": 0.0,
        },
        "gauges": [{"name": "gauge", "y": 5.65e-3 / 2, "length": 5.65e-3}],
        "modes": {
            "source": "cantilever",
            "count": 1,
            "natural_frequency_hz": [29.06 if air else 30.23],
            "damping_ratio": [0.0129 if air else 0.0089],
        },
        "kinematics": {"type": "sinusoidal", "frequency_hz": 10.0, "amplitude_deg": 45.0},
        "aero": {
            "model": "normal-drag",
            "C": 3.0,
            "density": 1.22 if air else 0.0,
            "coupling": coupling,
            "linearised": True,
        },
    }
    if structure in ("beam", "plate"):
        g = SCHWAB2019_GAUGE
        patch_mass = POLYIMIDE_DENSITY * g["length"] * g["width"] * g["thickness"]
        w = cfg["wing"]
        del w["mass"]
        w["density"] = (0.21e-3 - patch_mass) / (w["span"] * w["chord"] * w["thickness"])
        w["layers"] = [{
            "name": "gauge", "thickness": g["thickness"], "width": g["width"],
            "youngs_modulus": g["youngs_modulus"], "density": POLYIMIDE_DENSITY,
            "start": 0.0, "end": g["length"] / w["span"], "side": "top",
        }]
        cfg["modes"]["source"] = "beam"
        cfg["modes"]["elements"] = 40
    if structure == "plate":
        cfg["modes"].update(source="plate", elements=24, chord_elements=8)
        cfg["wing"]["layers"][0]["side"] = patch
    return copy.deepcopy(cfg)


#: body-rotation axes of `004_...txt` in flapjax wing axes at mid-stroke. Inferred from Table 5.1
#: (analytic): periodic Omega_Y twists the wing at f_r and periodic Omega_X at f_f +- f_r, which
#: the modal equations give for rotation about the span axis y and the wing normal z.
MOHREN2015_AXES = {"x": [0.0, 0.0, 1.0], "y": [0.0, 1.0, 0.0]}


#: `004_...txt` ch. 4.3 (release test): measured first bending and first twisting frequencies [Hz].
MOHREN2015_MEASURED_HZ = (22.5, 122.5)
#: the plate modes kept by `mohren2015_config(structure="plate")`: first bending, first torsion,
#: second bending and the first in-plane (chordwise in-plane bending) mode of the 24 lowest of
#: the 20 x 8 plate mesh, and the FE frequencies [Hz] of the last two (tested against the FE).
MOHREN2015_PLATE_SELECT = (0, 1, 2, 20)
MOHREN2015_PLATE_FE_HZ = (84.5, 1855.9)


def mohren2015_config(rotation: str | None = None, axis: str = "x",
                      frame: str = "inertial", structure: str = "beam") -> dict:
    """Config dict of the flapping acrylic plate of Mohren (2015), `004_d85614fd45cd03be.txt`.

    Sources and assumptions:

    - Plate (Table 2.1): 50 x 20 x 0.127 mm, E = 3 GPa, rho = 1180 kg/m^3. The table's
      m = 1.5e-5 kg disagrees with its own dimensions and density (1.50e-4 kg) and with the
      1.5e-4 kg of the inertial-force estimate of ch. 2.1; we use the density. Poisson's ratio
      0.35 (acrylic; not given).
    - Gauges (ch. 2.2, Fig. 2.5): two probes 5 mm from the root and 2 mm from each edge,
      symmetric about the span axis: `left` at x = +8 mm, `right` at x = -8 mm, grid length
      3 mm (the OMEGA 3 mm gauges of ch. 4.2), spanwise, on the top surface.
    - Root offset 10 mm from the flapping axis ("a radial offset of 10 mm", ch. 2.2).
    - Kinematics: 15 deg at 10 Hz, sinusoidal (ch. 2.2). `rotation="constant"`: 3 rev/s about
      the thesis' `axis` ("x" or "y"; `MOHREN2015_AXES` maps them to wing axes); `"periodic"`:
      30 deg at 3 Hz (Fig. 2.2, Table 2.2). The response period is then 1 s.
      `frame="wing"` holds the body rate fixed in wing axes, the approximation of the
      thesis' Euler-Lagrange model (eq. 3.20; see `BodyRotation`), for comparison with its
      analytic column of Table 5.1.
    - Modes: beam FE with plate torsion (`torsion="plate"`: the twist also bends the chordwise
      fibres, with the warping restrained at the clamp, so twist shows as a left-right strain
      difference at the probes), 3 modes (first bending, first torsion, second bending). The
      release test
      (ch. 4.3) measured 22.5 Hz (bending) and 122.5 Hz (twisting) and states that the computed
      (FE) eigenfrequencies are "quite a bit lower"; the beam with plate torsion gives 13.1
      and 68.5 Hz.
    - Damping: mass-proportional, eta = 0.66 1/s (eq. 3.53), i.e. zeta_k = eta / (2 w_k).
    - Aerodynamics: none, as the Euler-Lagrange model of ch. 3.1 (Q_i = 0, eq. 3.54).
    - `structure="plate"`: flat-shell plate modes (`flapjax.modes.plate`, 20 x 8 elements,
      clamped root edge), of which four are kept (`MOHREN2015_PLATE_SELECT`): first bending,
      first torsion, second bending, and the first in-plane mode (chordwise bending in the
      plate's plane, 1856 Hz), which carries the Coriolis force of the flapping velocity (it
      lies in the wing's plane; see `tests/test_mohren_axes.py` for what each axis does). The
      plate FE gives 13.5 and 69.1 Hz for the first bending and twisting modes, where the
      release test (ch. 4.3) measured 22.5 and 122.5 Hz: as for the paper wing of `000_...txt`,
      the measured values replace them for the dynamics (the FE shapes are kept); at the FE's
      13.5 Hz the 10 Hz flapping drives the lightly damped plate to a tip amplitude of 58 % of
      the span, outside the linear model. The other two keep their FE frequencies
      (`MOHREN2015_PLATE_FE_HZ`). The gauges read membrane plus bending strain.
    """
    if structure not in ("beam", "plate"):
        raise InputError(f"structure must be 'beam' or 'plate', got {structure!r}")
    if structure == "plate":
        cfg = mohren2015_config(rotation, axis, frame)
        cfg["modes"] = {"source": "plate", "count": 24, "elements": 20, "chord_elements": 8,
                        "select": list(MOHREN2015_PLATE_SELECT),
                        "natural_frequency_hz": [*MOHREN2015_MEASURED_HZ,
                                                 *MOHREN2015_PLATE_FE_HZ],
                        "mass_proportional_damping": 0.66}
        return cfg
    return {
        "wing": {"span": 0.05, "chord": 0.02, "thickness": 0.127e-3, "youngs_modulus": 3.0e9,
                 "density": 1180.0, "poisson_ratio": 0.35, "root_offset": 0.01},
        "gauges": [{"name": "left", "y": 5e-3, "length": 3e-3, "x": 8e-3},
                   {"name": "right", "y": 5e-3, "length": 3e-3, "x": -8e-3}],
        "modes": {"source": "beam", "count": 3, "elements": 40, "torsion": "plate",
                  "mass_proportional_damping": 0.66},
        "kinematics": {"type": "sinusoidal", "frequency_hz": 10.0, "amplitude_deg": 15.0,
                       **_mohren_rotation(rotation, axis, frame)},
        "aero": {"model": "vacuum"},
    }


def _mohren_rotation(rotation, axis, frame="inertial") -> dict:
    if rotation is None:
        return {}
    extra = {} if frame == "inertial" else {"frame": frame}
    if axis not in MOHREN2015_AXES:
        raise InputError(f"mohren2015 axis must be x or y, got {axis!r}")
    if rotation == "constant":
        return {"body_rotation": {"axis": MOHREN2015_AXES[axis], "rate_hz": 3.0, **extra}}
    if rotation == "periodic":
        return {"body_rotation": {"axis": MOHREN2015_AXES[axis], "amplitude_deg": 30.0,
                                  "frequency_hz": 3.0, **extra}}
    raise InputError(f"mohren2015 rotation must be None, constant or periodic, got {rotation!r}")


#: `003_...txt` sect. 2: CFRP rod diameter and EPP plate thickness of the two models [m].
RESONANT_WING = {1: {"rod": 1.0e-3, "plate": 1.5e-3, "chord_scale": 1.0},
                 2: {"rod": 1.2e-3, "plate": 2.0e-3, "chord_scale": 1.2}}


def resonant_wing_config(model: int = 2, structure: str = "beam") -> dict:
    """Config dict of the resonant-type elastic flapping wing, `003_216a003558f2dc3b.txt`.

    Sources and assumptions:

    - Materials (sect. 2.2): CFRP E = 108.5 GPa, rho = 1500 kg/m^3; EPP foam E = 1.11 MPa,
      rho = 31.66 kg/m^3; Poisson's ratio 0.3 (shear moduli from it, as an isotropic FE model).
    - Rod diameter 1.0 mm (model 1) / 1.2 mm (model 2); plate 1.5 / 2.0 mm (sect. 2.1).
    - Rod clamped 10 mm from the plate (sect. 2.1); the free length is 110 mm, the semi-span of
      "the best wing we developed" (sect. 1): a 10 mm bare rod and a 100 mm plate (assumed).
      The bare segment is a 1 mm-wide strip of EPP under the rod (its stiffness and mass are
      below 0.1 % of the rod's).
    - Planform (the paper gives only Fig. 3, a dragonfly hind wing): a straight leading edge
      along the rod and a chord tapering linearly from 36 mm at the plate root to 30 mm at
      mid-span and 12 mm at the tip (model 1, mean chord about 27 mm, aspect ratio about 4);
      model 2 is "expanded 1.2 times to chord direction". The rod lies on the top surface at
      the leading edge.
    - The beam model has spanwise bending and torsion only: the chordwise-bending plate modes of
      sect. 3.1 (54.3 Hz FE, 84 Hz measured for model 1) are outside it.
    - Kinematics (sect. 2.1): the rod is clamped on a 30 mm arm oscillated by 10 deg about the
      flapping axis, i.e. root_offset = 30 mm with sinusoidal flapping, the base motion
      $(R_r + \\phi_0 Z)\\sin\\omega t$ of eq. 2 with $R_r = 30\\,\\mathrm{mm}\\cdot\\phi_0$; at
      50 Hz (model 1) / 60 Hz (model 2), the frequencies of the thrust peaks (sect. 3.2).
    - Damping 2 % per mode (not given); aerodynamics quasi-steady strip theory in air (the
      paper uses CFD), with its added mass (the natural frequencies are the vacuum FE ones).
    - `structure="plate"` (sect. 2.2: "Beam elements and plate elements were used to model the
      CFRP rod and EPP plate"): flat-shell plate modes of the 100 mm plate (20 x 6 elements)
      with the rod as a beam stiffener on its leading edge (on the top surface, offset by
      rigid links) that runs on as a bare 10 mm stub to the clamp (`[modes] support = "rod"`);
      the plate's own root edge is free. Four out-of-plane modes, as the paper's four
      (`select`: the in-plane mode, the rod bending in the wing's plane, between the second
      and third, is left out; the paper's laser meter measured out-of-plane motion only).
      Model 2: 42.5, 73.1, 102.1 and 158.1 Hz in vacuum (measured, in air: 31.5, 84, 137,
      268 Hz), 33.5 and 61.3 Hz for the first two with the air's added mass.
    """
    if model not in RESONANT_WING:
        raise InputError(f"resonant wing model must be 1 or 2, got {model!r}")
    if structure not in ("beam", "plate"):
        raise InputError(f"structure must be 'beam' or 'plate', got {structure!r}")
    if structure == "plate":
        cfg = resonant_wing_config(model)
        cfg["modes"] = {"source": "plate", "count": 5, "elements": 20, "chord_elements": 6,
                        "support": "rod", "stub_length": 0.010, "select": [0, 1, 3, 4],
                        "damping_ratio": 0.02}
        return cfg
    p = RESONANT_WING[model]
    d, t, k = p["rod"], p["plate"], p["chord_scale"]
    s0 = 0.010 / 0.110
    return {
        "wing": {
            "span": 0.110, "root_offset": 0.030,
            "stations": [0.0, s0 - 1e-6, s0, s0 + 0.5 * (1 - s0), 1.0],
            "chord": [d, d, 0.036 * k, 0.030 * k, 0.012 * k], "leading_edge": 0.0,
            "thickness": t, "youngs_modulus": 1.11e6, "density": 31.66, "poisson_ratio": 0.3,
            "layers": [{"name": "rod", "shape": "round", "thickness": d, "x": -d / 2,
                        "youngs_modulus": 108.5e9, "density": 1500.0, "poisson_ratio": 0.3,
                        "side": "top"}],
        },
        "modes": {"source": "beam", "count": 4, "elements": 40, "damping_ratio": 0.02},
        "kinematics": {"type": "sinusoidal", "frequency_hz": 50.0 if model == 1 else 60.0,
                       "amplitude_deg": 10.0},
        "aero": {"model": "quasi-steady", "density": 1.22, "coupling": "two-way"},
    }


#: `002_...txt` sect. 2.1: the carbon fibre of the frame (E [Pa], rho [kg/m^3]) and the two
#: chordwise sub-beams (rod diameters d1, d2 [m]).
PAN2024_CARBON = {"youngs_modulus": 230e9, "density": 1490.0}
PAN2024_SUB_BEAMS = (1.0e-3, 0.6e-3)
#: the plate modes kept by `pan2024_config(structure="plate")`: of the 39 lowest of the 20 x 6
#: mesh, the two in which the leading-edge beam moves (its largest |W| above 0.2 of the mode's
#: largest |W|); the other 37 are film-panel modes with the leading edge still.
PAN2024_PLATE_SELECT = (12, 38)


def pan2024_config(structure: str = "beam") -> dict:
    """Config dict of the dragonfly-like rotor wing DW-A of Pan et al. (2024), `002_...txt`.

    Sources and assumptions:

    - Semi-span R = 160 mm (sect. 2.2) and aspect ratio R/c = 2.67 (sect. 2.1): root chord
      60 mm. Planform (Fig. 1b is not in the text): straight leading edge, chord 60 mm to 50 %
      of the span, 45 mm at 80 % and 15 mm at the tip, for the backward-curved tip "at 80 % to
      90 % of the span".
    - Film: polyimide 0.015 mm, rho = 1420 kg/m^3, E = 2.5 GPa (sect. 2.1), Poisson's ratio 0.34.
    - Leading-edge beam: carbon/epoxy, rho = 1490 kg/m^3, E = 230 GPa; its "thickness e" tapers
      from 3.5 mm at the root to 1.5 mm at the tip. We read e as the in-plane width of a strip
      cut from 0.3 mm carbon sheet (assumed): EI = 1.8e-3 N m^2 at the root, the order of the
      equivalent stiffness of the FW-A/FW-B wings implied by their 19-77 mm tip deflections at
      10 Hz (sect. 3.4). The chordwise sub-beams (d = 1 and 0.6 mm rods) are left out.
    - Kinematics: the flapping-wing rotor of eqs. 1-2 (`flapping_rotor`): flapping +-30 deg
      (Phi = 60 deg) at 10 Hz, passive pitch -10 deg (downstroke) / 30 deg (upstroke) with a
      turn of 0.2 of the period (assumed), the rotor turning leading edge first at 4 rev/s
      (assumed: the passive speed, where the mean yaw torque vanishes, is not solved for).
    - Aerodynamics: quasi-steady strip theory in air.
    - Two modes (21.7 Hz bending, 89.4 Hz coupled): with the third (136 Hz) the Newton solve of
      the quasi-steady rotor does not converge (open issue).
    - Damping 2 % per mode (not given).
    - `structure="plate"` (the preset `pan2024_dw_a`): flat-shell plate modes
      (`flapjax.modes.plate`, 20 x 6 elements, the root edge clamped) of the film with
      - the leading-edge strip as a beam stiffener on the leading-edge mesh line
        (`[modes] beam_layers`; its axis 0.3 mm above the film on a rigid link, at its true
        x = -e/2): the same rect section as the beam model, so the plate's static cantilever
        EI of eq. 12 is the strip's. As a laminate region instead, the strip would take the
        width of the mesh's first column (2.5 mm at 60 mm chord), 29 % short at the root.
      - the two chordwise sub-beams as round rods across the whole chord on top of the film
        (`[[modes.chordwise_beams]]`). The text gives their diameters (d1 = 1 mm, d2 = 0.6 mm)
        and not their positions (Fig. 1b only). Assumed, following the venation the paper
        imitates (sect. 3.4: the veins thin from root to tip): one of each, the 1 mm rod on
        the root chord and the 0.6 mm rod at mid-span (s = 0.5, where the planform's chord
        starts to narrow). The clamped root edge stands for the root rod carrying the film's
        root chord on the sleeve-pin (its bare cantilever frequency, about 480 Hz, is far
        above the modes kept), so the 1 mm rod adds nothing to the clamped modes; it is
        listed for the record. The backward curve of the leading-edge beam round the tip
        (sect. 3.3: it "encloses the wingtip") is not modelled: the planform's leading edge is
        straight, as in the beam model.
      - no pre-tension of the film (the paper gives none) and no stress stiffening: the
        rotor's spin (4 rev/s, Omega = 25 rad/s) adds about K Omega^2, with Southwell's
        K = 1.19, to omega^2 of the leading-edge bending mode: +1.4 % in frequency; the
        film's spanwise centrifugal tension (rho t Omega^2 R^2 / 2 = 1.7e-4 N/m at the root)
        changes its panel modes by far less than their spread;
        `flapjax.modes.prestress` does not take stiffeners.
      The 15 um film has almost no bending stiffness of its own (D = 8e-7 N m), so 37 of the
      39 lowest modes are film-panel modes (from 3.3 Hz at this mesh, twelve of them below
      26 Hz; the trailing edge moving, the leading edge still), which a linear plate without
      membrane tension
      cannot stiffen; the two modes kept (`PAN2024_PLATE_SELECT`) are those in which the
      leading-edge beam moves: its bending, 26.2 Hz (the beam model: 21.7 Hz, with the film
      held rigid across the chord), and a second bending coupled with the film, 105 Hz. This
      is the paper's own structural description (eq. 7: a bending and a twist coordinate of
      the wing), not a fit; the frame modes mix with neighbouring film modes (on a 30 x 8
      mesh the 26 Hz mode splits into two at 25.0 and 25.7 Hz), so the frequencies are good
      to a few per cent only. The paper publishes no natural frequencies; eq. 12's measured
      EI is in Fig. 21(b) only.
      Aerodynamics: the beam preset's quasi-steady terms (translational + rotational + added
      mass), two-way, with the strip pressure projected on each strip's chord line
      (`aero.load_shape = "chord-line"`, the line the strip kinematics see; see
      `flapjax.aero.QuasiSteady`). With the default projection on the modes' cambered surface
      the two-way solve diverges (status 2 at 80 to 1280 steps per period): the strip forces
      of the chord line do work on the film's camber, which they do not see, and pump the
      film-carrying modes (without the rotational term it solves, 0.0243 N per wing). With the
      chord-line projection: status 0, Floquet multiplier 0.02, 0.0343 N mean lift per wing
      (one-way: 0.0234 N, C_l = 0.41; the beam preset two-way: 0.0220 N, C_l = 0.39).
    """
    if structure not in ("beam", "plate"):
        raise InputError(f"structure must be 'beam' or 'plate', got {structure!r}")
    if structure == "plate":
        cfg = pan2024_config()
        rods = [{"name": name, "station": s, "diameter": d, "side": "top", "poisson_ratio": 0.3,
                 **PAN2024_CARBON}
                for name, s, d in (("root_sub_beam", 0.0, PAN2024_SUB_BEAMS[0]),
                                   ("mid_sub_beam", 0.5, PAN2024_SUB_BEAMS[1]))]
        cfg["modes"] = {"source": "plate", "count": 39, "elements": 20, "chord_elements": 6,
                        "beam_layers": ["leading_edge_beam"], "chordwise_beams": rods,
                        "select": list(PAN2024_PLATE_SELECT), "damping_ratio": 0.02}
        cfg["aero"]["load_shape"] = "chord-line"  # the film cambers: see the docstring
        return cfg
    e_root, e_tip, h = 3.5e-3, 1.5e-3, 0.3e-3
    stations = [0.0, 0.5, 0.8, 1.0]
    widths = [e_root + (e_tip - e_root) * s for s in stations]
    return {
        "wing": {
            "span": 0.160, "stations": stations, "chord": [0.060, 0.060, 0.045, 0.015],
            "leading_edge": 0.0, "thickness": 0.015e-3, "youngs_modulus": 2.5e9,
            "density": 1420.0, "poisson_ratio": 0.34,
            "layers": [{"name": "leading_edge_beam", "thickness": h, "width": widths,
                        "x": [-w / 2 for w in widths], **PAN2024_CARBON,
                        "poisson_ratio": 0.3, "side": "top"}],
        },
        "modes": {"source": "beam", "count": 2, "elements": 40, "damping_ratio": 0.02},
        "kinematics": {"type": "flapping-rotor", "frequency_hz": 10.0, "amplitude_deg": 60.0,
                       "rotation_hz": 4.0, "pitch_down_deg": -10.0, "pitch_up_deg": 30.0,
                       "pitch_duration": 0.2},
        "aero": {"model": "quasi-steady", "density": 1.22, "coupling": "two-way"},
    }


#: preset name -> function returning its config dict; accepted wherever a CONFIG is expected.
CONFIGS = {
    "schwab2019-air": lambda: schwab2019_config("air", "two-way"),
    "schwab2019-air-one-way": lambda: schwab2019_config("air", "one-way"),
    "schwab2019-vacuum": lambda: schwab2019_config("vacuum", "two-way"),
    "schwab2019-air-beam": lambda: schwab2019_config("air", "two-way", "beam"),
    "schwab2019-vacuum-beam": lambda: schwab2019_config("vacuum", "two-way", "beam"),
    "schwab2019-air-plate": lambda: schwab2019_config("air", "two-way", "plate"),
    "schwab2019-air-one-way-plate": lambda: schwab2019_config("air", "one-way", "plate"),
    "schwab2019-vacuum-plate": lambda: schwab2019_config("vacuum", "two-way", "plate"),
    "schwab2019-air-plate-bonded": lambda: schwab2019_config("air", "two-way", "plate", "top"),
    "schwab2019-air-one-way-plate-bonded":
        lambda: schwab2019_config("air", "one-way", "plate", "top"),
    "schwab2019-vacuum-plate-bonded":
        lambda: schwab2019_config("vacuum", "two-way", "plate", "top"),
    # the source's wing is a plate: the plain names are plate modes, the beam ones `-beam`
    "mohren2015": lambda: mohren2015_config(structure="plate"),
    "mohren2015-constant-x": lambda: mohren2015_config("constant", "x", structure="plate"),
    "mohren2015-constant-y": lambda: mohren2015_config("constant", "y", structure="plate"),
    "mohren2015-periodic-x": lambda: mohren2015_config("periodic", "x", structure="plate"),
    "mohren2015-periodic-y": lambda: mohren2015_config("periodic", "y", structure="plate"),
    "mohren2015-constant-x-thesis": lambda: mohren2015_config("constant", "x", "wing",
                                                              structure="plate"),
    "mohren2015-beam": mohren2015_config,
    "mohren2015-beam-constant-x": lambda: mohren2015_config("constant", "x"),
    "mohren2015-beam-constant-y": lambda: mohren2015_config("constant", "y"),
    "mohren2015-beam-periodic-x": lambda: mohren2015_config("periodic", "x"),
    "mohren2015-beam-periodic-y": lambda: mohren2015_config("periodic", "y"),
    "mohren2015-beam-constant-x-thesis": lambda: mohren2015_config("constant", "x", "wing"),
    "resonant_wing_model1": lambda: resonant_wing_config(1, "plate"),
    "resonant_wing_model2": lambda: resonant_wing_config(2, "plate"),
    "resonant_wing_model1-beam": lambda: resonant_wing_config(1),
    "resonant_wing_model2-beam": lambda: resonant_wing_config(2),
    "pan2024_dw_a": lambda: pan2024_config("plate"),
    "pan2024_dw_a-beam": pan2024_config,
}

#: one-line description of each preset (`flapjax presets`).
DESCRIPTIONS = {
    "schwab2019-air": "paper wing of 000_...txt in air, two-way coupled, 1 cantilever mode",
    "schwab2019-air-one-way": "paper wing of 000_...txt in air, one-way coupled",
    "schwab2019-vacuum": "paper wing of 000_...txt in vacuum",
    "schwab2019-air-beam": "paper wing in air, beam FE modes with the gauge patch",
    "schwab2019-vacuum-beam": "paper wing in vacuum, beam FE modes with the gauge patch",
    "schwab2019-air-plate": "paper wing in air, plate FE modes, gauge patch at the mid-plane",
    "schwab2019-air-one-way-plate": "paper wing in air, one-way drag, plate FE modes",
    "schwab2019-vacuum-plate": "paper wing in vacuum, plate FE modes, gauge patch at mid-plane",
    "schwab2019-air-plate-bonded": "paper wing in air, plate FE modes, patch bonded on top",
    "schwab2019-air-one-way-plate-bonded": "paper wing in air, one-way drag, patch on top",
    "schwab2019-vacuum-plate-bonded": "paper wing in vacuum, plate FE modes, patch on top",
    "mohren2015": "flapping acrylic plate of 004_...txt, plate modes (in-plane mode kept), "
                  "two strain probes, no body rotation",
    "mohren2015-constant-x": "004_...txt plate modes, constant body rotation about thesis X",
    "mohren2015-constant-y": "004_...txt plate modes, constant body rotation about thesis Y",
    "mohren2015-periodic-x": "004_...txt plate modes, periodic body rotation about thesis X",
    "mohren2015-periodic-y": "004_...txt plate modes, periodic body rotation about thesis Y",
    "mohren2015-constant-x-thesis": "plate modes, constant X rotation, body rate fixed in wing "
                                    "axes (thesis eq. 3.20)",
    "mohren2015-beam": "004_...txt plate as beam modes, two strain probes, no body rotation",
    "mohren2015-beam-constant-x": "beam modes, constant body rotation about thesis X",
    "mohren2015-beam-constant-y": "beam modes, constant body rotation about thesis Y",
    "mohren2015-beam-periodic-x": "beam modes, periodic body rotation about thesis X",
    "mohren2015-beam-periodic-y": "beam modes, periodic body rotation about thesis Y",
    "mohren2015-beam-constant-x-thesis": "beam modes, constant X rotation, body rate fixed in "
                                         "wing axes (thesis eq. 3.20)",
    "resonant_wing_model1": "resonant CFRP-rod/EPP wing of 003_...txt, model 1, plate + rod "
                            "modes, quasi-steady air",
    "resonant_wing_model2": "resonant CFRP-rod/EPP wing of 003_...txt, model 2, plate + rod "
                            "modes, quasi-steady air",
    "resonant_wing_model1-beam": "resonant wing model 1 with beam modes (bending + torsion)",
    "resonant_wing_model2-beam": "resonant wing model 2 with beam modes (bending + torsion)",
    "pan2024_dw_a": "flapping-wing rotor wing DW-A of 002_...txt, plate modes: film + "
                    "leading-edge beam + chordwise sub-beams, quasi-steady air",
    "pan2024_dw_a-beam": "rotor wing DW-A with beam modes (the leading-edge beam), quasi-steady "
                         "air",
}
assert set(DESCRIPTIONS) == set(CONFIGS)
