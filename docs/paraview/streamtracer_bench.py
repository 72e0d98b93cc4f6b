# ParaView's side of bench_pvpython.sh: what a ParaView user does for tornado64_job.json's
# picture. Reads the field (legacy VTK STRUCTURED_POINTS, vectors "velocity"), traces 100
# streamlines from ParaView's own seeds (a point cloud of 100 points in the sphere inscribed in
# the box, random generator seeded with 1, so every run has the same seeds), draws them as
# 16-sided capped tubes of the spec's thickness, lit (ParaView's default light kit), through
# the spec's camera, and saves one PNG. Run by bench_pvpython.sh as:
#   pvpython --force-offscreen-rendering streamtracer_bench.py FIELD.vtk VIEW.json OUT.png [--report]
# VIEW.json: the resolved view (camera, thickness, background) and size [width, height].
# --report prints the line and point counts and the render window's OpenGL strings.
import json
import sys

from paraview.simple import LegacyVTKReader, SaveScreenshot, Show, StreamTracer, Tube
from tracevol_view import tracevol_view
from vtkmodules.vtkCommonCore import vtkMath

field_vtk, view_json, out_png = sys.argv[1:4]
report = "--report" in sys.argv[4:]
view_spec = json.load(open(view_json))
width, height = view_spec["size"]

vtkMath.RandomSeed(1)  # the point cloud's generator: the same 100 seeds every run
reader = LegacyVTKReader(FileNames=[field_vtk])
reader.UpdatePipeline()  # the bounds below are the file's only once it is read
x0, x1, y0, y1, z0, z1 = reader.GetDataInformation().GetBounds()
sides = (x1 - x0, y1 - y0, z1 - z0)
diagonal = sum(s * s for s in sides) ** 0.5

tracer = StreamTracer(Input=reader, SeedType="Point Cloud")
tracer.Vectors = ["POINTS", "velocity"]
tracer.SeedType.Center = [(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2]
tracer.SeedType.Radius = min(sides) / 2
tracer.SeedType.NumberOfPoints = 100
tracer.IntegrationDirection = "BOTH"
tracer.IntegratorType = "Runge-Kutta 4-5"  # ParaView's default, its default steps and error
tracer.MaximumStreamlineLength = 10 * diagonal  # tracevol's default length and step budget
tracer.MaximumSteps = 20000

tubes = Tube(Input=tracer)
tubes.Radius = view_spec["thickness"]
tubes.NumberofSides = 16
tubes.Capping = 1

view = tracevol_view(view_spec)

display = Show(tubes, view)
display.ColorArrayName = ["POINTS", ""]  # one colour, not an array
display.DiffuseColor = [0.45, 0.58, 0.78]
display.Interpolation = "Gouraud"

SaveScreenshot(out_png, view, ImageResolution=[width, height])

if report:
    info = tracer.GetDataInformation()
    print(f"paraview lines: {info.GetNumberOfCells()} polylines, {info.GetNumberOfPoints()} points"
          " (each seed's forward and backward halves)")
    for line in view.GetRenderWindow().ReportCapabilities().splitlines():
        if line.startswith(("OpenGL renderer string", "OpenGL version string")):
            print("paraview " + line.strip())
