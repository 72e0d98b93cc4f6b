# ParaView's lit tubes for docs/paraview: the lines tracevol wrote (lines.vtk) as 16-sided
# tubes of the same radius, the same camera, colour, light and Phong terms, one PNG.
# Run by make_comparison.sh as: pvpython tubes.py LINES.vtk CAMERA.json OUT.png
import json
import sys

from paraview.simple import AddLight, ColorBy, LegacyVTKReader, SaveScreenshot, Show, Tube
from tracevol_view import tracevol_view

lines_vtk, camera_json, out_png = sys.argv[1:4]
view_spec = json.load(open(camera_json))
camera, lighting = view_spec["camera"], view_spec["lighting"]

reader = LegacyVTKReader(FileNames=[lines_vtk])
tubes = Tube(Input=reader)
tubes.Radius = view_spec["thickness"]
tubes.NumberofSides = 16
tubes.Capping = 1

view = tracevol_view(view_spec)
width, height = view_spec["size"]

# One directional light from tracevol's light_dir (towards the light), no light kit.
view.UseLight = 0
light = AddLight(view=view)
light.Coords = "Scene"
light.Type = "Directional"
light.Position = [camera["target"][i] + lighting["light_dir"][i] for i in range(3)]
light.FocalPoint = camera["target"]
light.Intensity = 1.0

display = Show(tubes, view)
ColorBy(display, None)
display.DiffuseColor = view_spec["color"]
display.AmbientColor = view_spec["color"]
display.Ambient = lighting["ambient"]
display.Diffuse = lighting["diffuse"]
display.Specular = lighting["specular"]
display.SpecularPower = lighting["shininess"]
display.Interpolation = "Gouraud"  # per-vertex normals of 16 sides: smooth tubes

SaveScreenshot(out_png, view, ImageResolution=[width, height])
