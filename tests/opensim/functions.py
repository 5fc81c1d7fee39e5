#!/usr/bin/env python3
"""OpenSim's own evaluation of its functions of one variable, for colloc's
`model::function::Curve` to be compared with (tests/opensim_functions.rs).

Usage:
    python functions.py --model subject01.osim --out OUT.json

Needs the `opensim` package (PyPI, 4.6). Evaluates, with `calcValue` and
`calcDerivative` (orders 1, 2 and, where OpenSim has it, 3):

- every function of every CustomJoint TransformAxis of the model (the knee's
  MultiplierFunction of SimmSpline, LinearFunction, Constant) and every
  MovingPathPoint location function (MultiplierFunction of SimmSpline),
  read by OpenSim from the file (labels `joint/axis` and
  `muscle/point/x_location`);
- random SimmSplines of 2 to 15 points, random PolynomialFunctions of degree
  0 to 6, LinearFunctions, MultiplierFunctions (also nested);
- a `NaturalCubicSpline` element loaded from XML (OpenSim reads it as a
  SimmSpline; the concrete class name is recorded);

at random points inside and outside the knots, at the knots, and within and
just beyond SimmSpline's round-off distance (2e-13) of the end knots. Writes
each function's definition (as colloc's reader would see it) and the
evaluations to OUT.json.
"""

import argparse
import json
import os
import random
import tempfile

import opensim as osim


def derivative(f, order, x):
    v = osim.StdVectorInt()
    for _ in range(order):
        v.append(0)
    try:
        return f.calcDerivative(v, osim.Vector(1, x))
    except Exception:  # SimmSpline has orders 1 and 2 only
        return None


def describe(f):
    """The function's definition, as plain data."""
    name = f.getConcreteClassName()
    if name == "SimmSpline":
        s = osim.SimmSpline.safeDownCast(f)
        n = s.getSize()
        return {
            "class": name,
            "x": [s.getX(i) for i in range(n)],
            "y": [s.getY(i) for i in range(n)],
        }
    if name == "MultiplierFunction":
        m = osim.MultiplierFunction.safeDownCast(f)
        return {"class": name, "scale": m.getScale(), "function": describe(m.getFunction())}
    if name == "LinearFunction":
        c = osim.LinearFunction.safeDownCast(f).getCoefficients()
        return {"class": name, "slope": c.get(0), "intercept": c.get(1)}
    if name == "Constant":
        return {"class": name, "value": osim.Constant.safeDownCast(f).getValue()}
    if name == "PolynomialFunction":
        c = osim.PolynomialFunction.safeDownCast(f).getCoefficients()
        return {"class": name, "coefficients": [c.get(i) for i in range(c.size())]}
    raise ValueError(f"no description for {name}")


def knots(d):
    if d["class"] == "SimmSpline":
        return d["x"]
    if d["class"] == "MultiplierFunction":
        return knots(d["function"])
    return []


def points(d, rng):
    k = knots(d)
    lo, hi = (k[0], k[-1]) if k else (-2.0, 2.0)
    w = hi - lo
    out = [rng.uniform(lo - 0.3 * w, hi + 0.3 * w) for _ in range(150)]
    out += k
    for end in ([k[0], k[-1]] if k else []):
        for e in (1e-13, 1.9e-13, 3e-13, 1e-9, 1e-6):
            out += [end - e, end + e]
    return out


def evaluate(label, f, rng):
    d = describe(f)
    rows = []
    for x in points(d, rng):
        rows.append(
            [x, f.calcValue(osim.Vector(1, x))]
            + [derivative(f, k, x) for k in (1, 2, 3)]
        )
    case = {"label": label, "definition": d, "concrete_class": f.getConcreteClassName(), "rows": rows}
    return case


def xml(d):
    """The OpenSim XML element of a definition."""
    c = d["class"]
    nums = lambda v: " ".join(repr(float(t)) for t in v)
    if c in ("SimmSpline", "NaturalCubicSpline"):
        return f'<{c} name="f"><x>{nums(d["x"])}</x><y>{nums(d["y"])}</y></{c}>'
    if c == "MultiplierFunction":
        return (f'<MultiplierFunction name="f"><function>{xml(d["function"])}</function>'
                f'<scale>{d["scale"]!r}</scale></MultiplierFunction>')
    if c == "LinearFunction":
        return f'<LinearFunction name="f"><coefficients>{nums([d["slope"], d["intercept"]])}</coefficients></LinearFunction>'
    if c == "PolynomialFunction":
        return f'<PolynomialFunction name="f"><coefficients>{nums(d["coefficients"])}</coefficients></PolynomialFunction>'
    if c == "Constant":
        return f'<Constant name="f"><value>{d["value"]!r}</value></Constant>'
    raise ValueError(c)


def load(d, directory, keep):
    """The OpenSim function of a definition, read by OpenSim from XML."""
    path = os.path.join(directory, f"f{len(keep)}.xml")
    with open(path, "w") as fh:
        fh.write('<?xml version="1.0" encoding="UTF-8" ?>\n<OpenSimDocument Version="40000">\n'
                 + xml(d) + "\n</OpenSimDocument>\n")
    obj = osim.OpenSimObject.makeObjectFromFile(path)
    keep.append(obj)
    return osim.Function.safeDownCast(obj)


def random_spline(rng, n):
    x = [rng.uniform(-2.0, 0.0)]
    for _ in range(n - 1):
        x.append(x[-1] + rng.uniform(0.02, 1.0))
    return {"class": "SimmSpline", "x": x, "y": [rng.uniform(-1.0, 1.0) for _ in range(n)]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    # OpenSim opens opensim.log lazily, in the current directory at the first
    # message, which is the model's directory while the model loads: the log
    # goes to a temporary directory instead (the messages still go to the
    # console).
    osim.Logger.addFileSink(os.path.join(tempfile.mkdtemp(), "opensim.log"))
    rng = random.Random(2121)
    keep = []  # the Python objects must outlive their use (SWIG ownership)
    cases = []

    model = osim.Model(a.model)
    for joint in model.getJointSet():
        cj = osim.CustomJoint.safeDownCast(joint)
        if cj is None:
            continue
        st = cj.getSpatialTransform()
        for i in range(6):
            ta = st.getTransformAxis(i)
            label = f"{cj.getName()}/{ta.getName()}"
            cases.append(evaluate(label, ta.get_function(), rng))
    for muscle in model.getMuscles():
        points = muscle.getGeometryPath().getPathPointSet()
        for i in range(points.getSize()):
            mp = osim.MovingPathPoint.safeDownCast(points.get(i))
            if mp is None:
                continue
            for axis, f in (("x", mp.get_x_location()), ("y", mp.get_y_location()),
                            ("z", mp.get_z_location())):
                label = f"{muscle.getName()}/{mp.getName()}/{axis}_location"
                cases.append(evaluate(label, f, rng))

    tmp = tempfile.mkdtemp()
    defs = []
    for n in (2, 3, 3, 4, 4, 5, 6, 8, 11, 15):
        d = random_spline(rng, n)
        defs.append((f"SimmSpline n={n}", d))
        m = {"class": "MultiplierFunction", "scale": rng.uniform(-3.0, 3.0), "function": d}
        defs.append((f"MultiplierFunction of SimmSpline n={n}", m))
    inner = {"class": "MultiplierFunction", "scale": 0.8, "function": random_spline(rng, 7)}
    defs.append(("MultiplierFunction of MultiplierFunction",
                 {"class": "MultiplierFunction", "scale": -1.7, "function": inner}))
    for degree in range(7):
        c = [rng.uniform(-2.0, 2.0) for _ in range(degree + 1)]
        defs.append((f"PolynomialFunction degree {degree}", {"class": "PolynomialFunction", "coefficients": c}))
    defs.append(("LinearFunction", {"class": "LinearFunction", "slope": -0.75, "intercept": 0.125}))
    defs.append(("Constant", {"class": "Constant", "value": 0.3}))
    d = random_spline(rng, 9)
    d["class"] = "NaturalCubicSpline"
    defs.append(("NaturalCubicSpline element (OpenSim reads a SimmSpline)", d))
    for label, d in defs:
        case = evaluate(label, load(d, tmp, keep), rng)
        case["definition"] = d  # as written, NaturalCubicSpline included
        cases.append(case)

    with open(a.out, "w") as fh:
        json.dump({"opensim_version": osim.GetVersion(), "cases": cases}, fh)
    print(f"{len(cases)} functions, {sum(len(c['rows']) for c in cases)} points")


if __name__ == "__main__":
    main()
