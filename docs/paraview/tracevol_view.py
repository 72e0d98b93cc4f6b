# The render view of a tracevol view for the pvpython scripts here (tubes.py,
# streamtracer_bench.py): size, background and camera from VIEW.json (the resolved spec's
# camera and background, and size [width, height]), no orientation axes.
from paraview.simple import GetActiveViewOrCreate


def tracevol_view(view_spec):
    camera = view_spec["camera"]
    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = view_spec["size"]
    view.OrientationAxesVisibility = 0
    view.Background = view_spec["background"][:3]
    try:  # ParaView 5.10+: the background is the palette's unless told otherwise
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    view.CameraPosition = camera["eye"]
    view.CameraFocalPoint = camera["target"]
    view.CameraViewUp = camera["up"]
    view.CameraViewAngle = camera["fov_deg"]  # vertical, as tracevol's
    return view
