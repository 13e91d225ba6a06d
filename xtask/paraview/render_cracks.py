"""Renders a crack picture from an mca VTK state file, like the paper's Figs. 5-6: the
automata as small grey spheres (faint, so the inside shows), the broken pairs as red tubes,
seen from an oblique viewpoint, in the sample's initial configuration (the state's
displacements taken back), so that every broken pair is one diameter long where it lay and
an automaton thrown off after fracture does not draw a long line across the picture. Run by `cargo xtask reproduce-fig6` with ParaView's pvpython
(under xvfb-run when there is no display):

    pvpython xtask/paraview/render_cracks.py STATE.vtu OUT.png "TITLE"
"""

import sys

from paraview.simple import (
    CreateView,
    ExtractSurface,
    GetActiveCamera,
    Render,
    SaveScreenshot,
    Show,
    Text,
    Threshold,
    Tube,
    WarpByVector,
    XMLUnstructuredGridReader,
)

state, out, title = sys.argv[1], sys.argv[2], sys.argv[3] if len(sys.argv) > 3 else ""

view = CreateView("RenderView")
view.ViewSize = [900, 900]
view.Background = [1.0, 1.0, 1.0]
try:
    view.UseColorPaletteForBackground = 0
except AttributeError:
    pass
view.OrientationAxesVisibility = 0

loaded = XMLUnstructuredGridReader(FileName=[state])
reader = WarpByVector(Input=loaded)
reader.Vectors = ["POINTS", "displacement_m"]
reader.ScaleFactor = -1.0
reader.UpdatePipeline()
bounds = reader.GetDataInformation().GetBounds()
size = max(bounds[1] - bounds[0], bounds[3] - bounds[2], bounds[5] - bounds[4])
radius = reader.PointData["radius_m"].GetRange()[0]

# the automata: small faint spheres
spheres = Show(reader, view)
spheres.SetRepresentationType("Point Gaussian")
spheres.GaussianRadius = 0.35 * radius
spheres.ColorArrayName = [None, ""]
spheres.AmbientColor = spheres.DiffuseColor = [0.55, 0.55, 0.58]
spheres.Opacity = 0.25

# the broken pairs (pair_state 0 on the pair cells): red tubes
broken = Threshold(Input=reader)
broken.Scalars = ["CELLS", "pair_state"]
try:
    broken.LowerThreshold, broken.UpperThreshold = -0.5, 0.5
except AttributeError:
    broken.ThresholdRange = [-0.5, 0.5]
broken.UpdatePipeline()
n_broken = broken.GetDataInformation().GetNumberOfCells()
if n_broken > 0:
    # Tube takes polygonal data: the thresholded lines as polydata first
    tubes = Tube(Input=ExtractSurface(Input=broken))
    tubes.Radius = 0.25 * radius
    tubes.NumberofSides = 8
    shown = Show(tubes, view)
    shown.ColorArrayName = [None, ""]
    shown.AmbientColor = shown.DiffuseColor = [0.8, 0.1, 0.1]

label = Text(Text=f"{title}\n{n_broken} broken pairs")
label_shown = Show(label, view)
label_shown.Color = [0, 0, 0]
label_shown.FontSize = 20
label_shown.WindowLocation = "Upper Left Corner"

camera = GetActiveCamera()
cx, cy, cz = [(bounds[2 * k] + bounds[2 * k + 1]) / 2 for k in range(3)]
camera.SetFocalPoint(cx, cy, cz)
camera.SetPosition(cx + 2.2 * size, cy - 2.6 * size, cz + 1.4 * size)
camera.SetViewUp(0, 0, 1)
view.ResetCamera()
camera.Zoom(1.25)
Render(view)
SaveScreenshot(out, view, ImageResolution=[900, 900])
print(f"wrote {out}: {n_broken} broken pairs")
