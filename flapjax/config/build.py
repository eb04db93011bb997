"""Config dict -> `Wing`, `Modes`, kinematics, aerodynamics and `FlappingWing`.

Every builder takes a dict already checked by `validate` (degrees and Hz converted to SI here,
once).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import kinematics as K
from ..aero import (
    SIGN_WIDTH,
    AddedMass,
    LeadingEdgeSuction,
    NormalDrag,
    PitchAddedMass,
    QuasiSteady,
    Rotational,
    Translational,
    Vacuum,
    finite_span_factor,
)
from ..errors import InputError
from ..model import FlappingWing
from ..modes import (
    beam_mode_table,
    beam_modes,
    cantilever_modes,
    plate_mode_table,
    plate_modes,
    table_modes,
)
from ..modes.plate import PLATE_CHORD_ELEMENTS, PLATE_ELEMENTS
from ..modes.stiffener import (
    chordwise_beams,
    split_stub,
    stiffener_layers,
    stiffeners,
    with_stations,
)
from ..params import REGISTRY
from ..wing import Layer, StrainGauge, Wing
from .schema import QS_TERMS, validate


def build_wing(cfg: dict):
    """The `Wing` of a validated config dict."""
    w = cfg["wing"]
    gauges = tuple(
        StrainGauge(name=g["name"], y=g["y"], length=g["length"], x=g.get("x", 0.0),
                    angle=np.deg2rad(g.get("angle_deg", 0.0)),
                    grid_height=g.get("grid_height", 0.0), side=g.get("side", "top"))
        for g in cfg.get("gauges", [])
    )
    layers = tuple(
        Layer(name=la["name"], thickness=la["thickness"], youngs_modulus=la["youngs_modulus"],
              density=la["density"], width=la.get("width"), x=la.get("x"),
              start=la.get("start", 0.0), end=la.get("end", 1.0),
              shear_modulus=la.get("shear_modulus"), poisson_ratio=la.get("poisson_ratio", 0.3),
              shape=la.get("shape", "rect"), side=la.get("side", "top"))
        for la in w.get("layers", [])
    )
    return Wing(
        span=w["span"], chord=w["chord"], thickness=w["thickness"],
        youngs_modulus=w["youngs_modulus"], mass=w.get("mass"), density=w.get("density"),
        root_offset=w.get("root_offset", 0.0), gauges=gauges, stations=w.get("stations"),
        leading_edge=w.get("leading_edge"), shear_modulus=w.get("shear_modulus"),
        poisson_ratio=w.get("poisson_ratio", 0.3), layers=layers,
    )


def build_modes(cfg: dict, wing=None):
    """The `Modes` of a validated config dict ([modes] source cantilever, beam, plate or
    table)."""
    wing = build_wing(cfg) if wing is None else wing
    m = cfg["modes"]
    keep = m.get("select")
    if keep is None:
        modes = _build_modes(m, wing)
    else:  # measured values and damping lists are per kept mode: applied after the selection
        plain = {k: v for k, v in m.items() if k not in ("natural_frequency_hz", "damping_ratio")}
        modes = _build_modes(plain, wing).select(keep)
        modes = modes.with_measured(natural_frequency_hz=m.get("natural_frequency_hz"),
                                    damping_ratio=m.get("damping_ratio", 0.0))
    eta = m.get("mass_proportional_damping")
    if eta is not None:
        # mass-proportional damping C = eta M (004_...txt eq. 3.53): zeta_k = eta / (2 w_k).
        if "damping_ratio" in m:
            raise InputError("modes.damping_ratio and modes.mass_proportional_damping are both "
                              "given; give one")
        REGISTRY["modes.mass_proportional_damping"].check(eta)
        modes = modes.with_measured(damping_ratio=eta / (2.0 * modes.natural_frequency))
    return modes


def _build_modes(m, wing):
    source = m.get("source", "cantilever")
    common = dict(natural_frequency_hz=m.get("natural_frequency_hz"))
    if source == "cantilever":
        return cantilever_modes(wing, m["count"], damping_ratio=m.get("damping_ratio", 0.0),
                                quadrature_points=m.get("quadrature_points"), **common)
    if source == "beam":
        return beam_modes(wing, m["count"], elements=m.get("elements", 40),
                          chord_points=m.get("chord_points", 2),
                          torsion=m.get("torsion", "st-venant"),
                          damping_ratio=m.get("damping_ratio", 0.0), **common)
    if source == "plate":
        return _plate(m, wing, common)
    return table_modes(wing, m["table"], m["count"], normalise=m.get("normalise", "apply"),
                       damping_ratio=m.get("damping_ratio"),
                       quadrature_points=m.get("quadrature_points", 48),
                       chord_points=m.get("chord_points", 3), **common)


def build_mode_table(cfg: dict, wing=None):
    """The `ModeTable` of a validated config's beam or plate modes (`beam_mode_table`,
    `plate_mode_table`; the mesh of [modes], all `count` modes, the model's frequencies), e.g.
    to read back with [modes] source = "table". The plate's mesh, stiffeners and support are
    those of `_plate`."""
    wing = build_wing(cfg) if wing is None else wing
    m = cfg["modes"]
    source = m.get("source", "cantilever")
    if source == "beam":
        return beam_mode_table(wing, m["count"], elements=m.get("elements", 40),
                               torsion=m.get("torsion", "st-venant"))
    if source == "plate":
        if m.get("support", "root") == "rod":
            # the stub's nodes are no plate nodes, and the plate starts outboard of the root
            raise InputError("a mode table of plate modes needs modes.support = \"root\" "
                             "(the rod stub's modes are not on the plate's grid)")

        def table(w, count, *, chord_points=None, damping_ratio=None, **kw):
            return plate_mode_table(w, count, **kw)  # at the nodes: its own quadrature

        return _plate(m, wing, {}, build=table)
    raise InputError(f"a mode table is written of beam or plate modes; modes.source is "
                     f"{source!r}")


def _plate(m, wing, common, build=plate_modes):
    """Plate modes with the wing's rods as beam stiffeners (`flapjax.modes.stiffener`) and
    the support of `[modes] support`: `"root"` (the root edge clamped) or `"rod"` (the first
    `stub_length` [m] of the span is a bare rod clamped at the root, the plate free at its own
    root: the resonant wing of `003_...txt`). `[modes] beam_layers` names rect layers built as
    beam stiffeners (left out of the plate's laminate) and `[[modes.chordwise_beams]]` adds
    rods across the chord on mesh rows at their stations (`with_stations`)."""
    elements = m.get("elements", PLATE_ELEMENTS)
    kw = dict(elements=elements, chord_elements=m.get("chord_elements", PLATE_CHORD_ELEMENTS),
              chord_points=m.get("chord_points", 2), damping_ratio=m.get("damping_ratio", 0.0),
              **common)
    beams = chordwise_beams(m.get("chordwise_beams", []))
    beam_layers = tuple(m.get("beam_layers", ()))
    names = {la.name: la for la in wing.layers}
    for n in beam_layers:
        if n not in names or names[n].shape != "rect" or names[n].width is None:
            raise InputError(f"modes.beam_layers: {n!r} is not a rect layer with a width of "
                             f"the wing (layers: {list(names)})")
    if m.get("support", "root") == "rod":
        if beams or beam_layers:
            raise InputError("modes.chordwise_beams and modes.beam_layers need modes.support "
                             "= \"root\" (not built with a rod stub)")
        if "stub_length" not in m:
            raise InputError("modes.support = \"rod\" needs modes.stub_length [m]")
        span = float(wing.span)
        if not 0.0 < m["stub_length"] < span:
            raise InputError(f"modes.stub_length must lie in (0, wing.span = {span:g} m), got "
                             f"{m['stub_length']!r}")
        f = m["stub_length"] / span
        st = None if wing.stations is None else np.asarray(wing.stations)
        if st is None or not np.any(np.abs(st - f) < 1e-9 * max(1.0, f)):
            at = [round(float(v) * span, 6) for v in ([] if st is None else st)]
            raise InputError(f"modes.stub_length = {m['stub_length']:g} m must end on a wing "
                             f"station (the plate starts there; stations at {at} m)")
        plate, stub = split_stub(wing, f)
        if not stiffener_layers(plate):
            raise InputError("modes.support = \"rod\" needs a round layer (the rod) in "
                             "wing.layers")
        return build(plate, m["count"], root="free", **kw, extra=stiffeners(
            plate, support="rod", stub_length=stub, rows=elements))
    plate, extra = plate_parts(m, wing, beams, beam_layers)
    return build(plate, m["count"], extra=extra, **kw)


def plate_parts(m, wing, beams=None, beam_layers=None):
    """The plate's `Wing` and its `extra` (`flapjax.modes.stiffener.Stiffeners`, or None) for
    a validated [modes] table with the root support: stations added at the chordwise beams
    (`with_stations`), the `beam_layers` left out of the plate's laminate and built as beams
    with the rods."""
    beams = chordwise_beams(m.get("chordwise_beams", [])) if beams is None else beams
    beam_layers = tuple(m.get("beam_layers", ())) if beam_layers is None else beam_layers
    if beams:
        wing = with_stations(wing, [b.station for b in beams])
    plate = dataclasses.replace(wing, layers=tuple(la for la in wing.layers
                                                  if la.name not in beam_layers))
    layers = stiffener_layers(wing) + beam_layers
    extra = (stiffeners(wing, layers=layers, rows=m.get("elements", PLATE_ELEMENTS),
                        chordwise=beams) if layers or beams else None)
    return plate, extra


def build_kinematics(k: dict):
    """The kinematics of a validated [kinematics] table (angles in degrees, rates in Hz)."""
    d = np.deg2rad
    kind = k.get("type", "sinusoidal")
    f = k["frequency_hz"]
    speed, direction = K.flight_from_velocity(k.get("flight_velocity"))
    flight = dict(flight_speed=speed, flight_direction=direction)
    if kind == "sinusoidal":
        kin = K.Sinusoidal(frequency=f, amplitude=d(k["amplitude_deg"]), **flight)
        if k.get("heave_amplitude"):
            kin = K.BaseExcitation(flapping=kin, heave=K.Harmonic(k["heave_amplitude"]))
    elif kind == "stroke-deviation-pitch":
        if k.get("stroke_shape", "sine") == "triangular":
            stroke = K.TriangularStroke(d(k["amplitude_deg"]), k.get("stroke_sharpness", 0.9))
        else:
            stroke = K.Harmonic(d(k["amplitude_deg"]))
        pitch = None
        if "pitch_deg" in k or "pitch_offset_deg" in k:
            if k.get("pitch_shape", "sine") == "square":
                pitch = K.SquarePitch(d(k.get("pitch_deg", 0.0)), k.get("pitch_sharpness", 3.0),
                                      d(k.get("pitch_timing_deg", 0.0)),
                                      d(k.get("pitch_offset_deg", 0.0)))
            else:
                pitch = K.Harmonic(d(k.get("pitch_deg", 0.0)), d(k.get("pitch_timing_deg", 0.0)),
                                   d(k.get("pitch_offset_deg", 0.0)), cosine=True)
        dev = None
        if "deviation_deg" in k:
            dev = K.Harmonic(d(k["deviation_deg"]), d(k.get("deviation_phase_deg", 0.0)))
        kin = K.StrokeDeviationPitch(frequency=f, stroke=stroke, deviation=dev, pitch=pitch,
                                     **flight)
    else:  # flapping-rotor
        kin = K.flapping_rotor(f, d(k["amplitude_deg"]), 2 * np.pi * k.get("rotation_hz", 0.0),
                               pitch_down=d(k.get("pitch_down_deg", -10.0)),
                               pitch_up=d(k.get("pitch_up_deg", 30.0)),
                               pitch_duration=k.get("pitch_duration", 0.2), **flight)
    b = k.get("body_rotation")
    if b:
        axis = b.get("axis", [1.0, 0.0, 0.0])
        if len(axis) != 3:
            raise InputError(f"kinematics.body_rotation.axis must have 3 values, got {axis!r}")
        if "rate_hz" in b:
            kin = K.BodyRotation(flapping=kin, axis=axis, rate=2 * np.pi * b["rate_hz"],
                                 frame=b.get("frame", "inertial"))
        else:
            if "amplitude_deg" not in b or "frequency_hz" not in b:
                raise InputError("kinematics.body_rotation needs rate_hz, or amplitude_deg "
                                  "and frequency_hz")
            kin = K.BodyRotation(flapping=kin, axis=axis, amplitude=d(b["amplitude_deg"]),
                                 frequency=b["frequency_hz"], frame=b.get("frame", "inertial"))
    return kin


def build_model(cfg: dict):
    """Validate a config dict and build the `FlappingWing` it describes."""
    validate(cfg)
    modes = build_modes(cfg)
    kin = build_kinematics(cfg["kinematics"])
    return FlappingWing(modes=modes, kinematics=kin, aero=build_aero(cfg))


def build_aero(cfg: dict):
    """The aerodynamic model of a validated config dict's [aero] table."""
    a = cfg["aero"]
    if a["model"] == "vacuum":
        aero = Vacuum()
    elif a["model"] == "quasi-steady":
        width = a.get("sign_width", SIGN_WIDTH)
        REGISTRY["aero.sign_width"].check(width)
        names = a.get("terms", list(QS_TERMS))
        stall = dict(stall_angle=float(np.deg2rad(a.get("stall_angle_deg", 20.0))),
                     stall_width=float(np.deg2rad(a.get("stall_width_deg", 10.0))),
                     span_factor=finite_span_factor(a.get("aspect_ratio")))
        attached = "suction" in names
        make = {"translational": lambda: Translational(sign_width=float(width),
                                                       attached=attached, **stall),
                "rotational": Rotational, "added-mass": AddedMass,
                "pitch-added-mass": PitchAddedMass,
                "suction": lambda: LeadingEdgeSuction(
                    efficiency=float(a.get("suction_efficiency", 1.0)),
                    span_efficiency=float(a.get("span_efficiency", 1.0)), **stall)}
        terms = tuple(make[t]() for t in names)
        aero = QuasiSteady(density=a["density"], terms=terms,
                           coupling=a.get("coupling", "two-way"),
                           circulation_lag=a.get("circulation_lag", False),
                           separation_lag=a.get("separation_lag", False),
                           load_shape=a.get("load_shape", "surface"))
    else:
        aero = NormalDrag(
            C=a["C"], density=a["density"], coupling=a.get("coupling", "two-way"),
            linearised=a.get("linearised", True),
        )
    return aero


def solver_options(cfg: dict) -> dict:
    """Keyword arguments for `steady_state`/`simulate` from the [solver] table."""
    s = cfg.get("solver", {})
    return {"steps_per_period": s["steps_per_period"]} if "steps_per_period" in s else {}
