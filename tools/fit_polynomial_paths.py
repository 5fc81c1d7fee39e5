#!/usr/bin/env python3
"""Fit OpenSim FunctionBasedPaths (MultivariatePolynomialFunction) to the
right leg's muscles of data/opensim/subject01.osim with OpenSim 4.6's own
PolynomialPathFitter, over the coordinates of the walk's inverse kinematics
(data/opensim/subject01_walk_IK.mot, converted to radians), and write a copy
of the model whose right-leg muscles have those function-based paths.

    python tools/fit_polynomial_paths.py WORKDIR OUT.osim

WORKDIR receives the fitter's output (it is scratch, not committed); the
model written to OUT.osim is data/opensim/subject01_fbp.osim. The left
leg's muscles are removed, so every muscle in the output is function-based.
"""
import os
import sys

import opensim as osim

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "data", "opensim")
RIGHT = ["hamstrings_r", "bifemsh_r", "glut_max_r", "iliopsoas_r", "rect_fem_r",
         "vasti_r", "gastroc_r", "soleus_r", "tib_ant_r"]


def main():
    work, out = sys.argv[1], sys.argv[2]
    os.makedirs(work, exist_ok=True)
    osim.Logger.removeFileSink()
    model = osim.Model(os.path.join(DATA, "subject01.osim"))
    # Keep only the right leg's muscles.
    fs = model.updForceSet()
    for i in reversed(range(fs.getSize())):
        name = fs.get(i).getName()
        if name not in RIGHT:
            fs.remove(i)
    model.finalizeConnections()
    model.initSystem()
    base = os.path.join(work, "base.osim")
    model.printToXML(base)

    # The IK table in radians with the coordinates' full paths as labels.
    table = osim.TimeSeriesTable(os.path.join(DATA, "subject01_walk_IK.mot"))
    model.initSystem()
    model.getSimbodyEngine().convertDegreesToRadians(table)
    labels = list(table.getColumnLabels())
    coords = model.getCoordinateSet()
    for i, lab in enumerate(labels):
        c = coords.get(lab)
        table.setColumnLabel(i, c.getAbsolutePathString() + "/value")
    table.removeTableMetaDataKey("inDegrees")
    table.addTableMetaDataString("inDegrees", "no")

    fitter = osim.PolynomialPathFitter()
    fitter.setModel(osim.ModelProcessor(base))
    fitter.setCoordinateValues(osim.TableProcessor(table))
    fitter.setOutputDirectory(work)
    fitter.setMaximumPolynomialOrder(5)
    fitter.setNumSamplesPerFrame(10)
    fitter.setNumParallelThreads(2)
    fitter.setGlobalCoordinateSamplingBounds(osim.Vec2(-15, 15))
    fitter.run()

    # <model name>_FunctionBasedPathSet.xml
    names = [f for f in os.listdir(work) if f.endswith("_FunctionBasedPathSet.xml")]
    fitted = os.path.join(work, names[0])
    proc = osim.ModelProcessor(base)
    proc.append(osim.ModOpReplacePathsWithFunctionBasedPaths(fitted))
    fbp = proc.process()
    fbp.initSystem()
    fbp.setName("subject01_fbp")
    fbp.printToXML(out)


if __name__ == "__main__":
    main()
