"""Opens an agglo case folder in ParaView: particles as spheres, bonds as lines, last time step.

    pvpython scripts/paraview-case.py CASE_DIR [--screenshot OUT.png] [--state OUT.pvsm]
                                      [--resolution 1280x800] [--bonds-by intact|failure_mode]
                                      [--interact]

CASE_DIR is the output folder of `agglo run` (particles.pvd, bonds.pvd, frames/). The particles
are drawn as spheres of their own radius (Glyph filter, sphere glyphs scaled by `radius`, scale
factor 2 because a sphere glyph has radius 0.5), coloured by `fragment_id`; the bonds as lines,
coloured by `intact` (grey intact, red broken) or by `failure_mode` (0 intact, 1 tensile,
2 shear). The view goes to the last time step, with the oblique camera of `agglo render`
framing the specimen as it was at t = 0 (the wall is the plane z = 0).

--screenshot writes a PNG, --state a ParaView state file (File > Load State in the GUI); both
may be given, and a state alone is written without rendering, so it needs no X server. With
neither, the pipeline is left for the user: in the ParaView GUI run the script from View >
Python Shell (Run Script) with the case folder in the environment variable AGGLO_CASE, or at
start-up (`AGGLO_CASE=outputs/default paraview --script=scripts/paraview-case.py`); under
pvpython, --interact opens a window where there is a display.

Off screen: `pvpython --force-offscreen-rendering scripts/paraview-case.py ...`. Debian 12's
ParaView 5.11 renders through GLX only, so even off screen it needs an X server: the wrapper
scripts/paraview-case starts a private Xvfb when there is no DISPLAY.
"""
import argparse
import math
import os
import sys

from paraview.simple import (ColorBy, GetActiveViewOrCreate, GetAnimationScene, GetColorTransferFunction, GetScalarBar,
                             GetTimeKeeper, Glyph, Interact, Plane, PVDReader, Render, SaveScreenshot, SaveState,
                             SetActiveSource, Show)


def parse(argv):
    p = argparse.ArgumentParser(prog="paraview-case.py", description=__doc__.splitlines()[0])
    p.add_argument("case_dir", help="output folder of `agglo run` (particles.pvd, bonds.pvd)")
    p.add_argument("--screenshot", metavar="OUT.png", help="write a PNG of the last time step")
    p.add_argument("--state", metavar="OUT.pvsm", help="write a ParaView state file")
    p.add_argument("--resolution", default="1280x800", help="screenshot size WIDTHxHEIGHT (default 1280x800)")
    p.add_argument("--bonds-by", choices=["intact", "failure_mode"], default="intact",
                   help="bond colouring (default intact)")
    p.add_argument("--interact", action="store_true", help="open an interactive window (needs a display)")
    return p.parse_args(argv)


def script_arguments():
    """The arguments after the script's name; none inside the GUI, where AGGLO_CASE names the case."""
    argv = list(getattr(sys, "argv", []) or [])
    # under pvpython argv[0] is this script; inside the GUI it is the host's, with the host's flags
    argv = argv[1:] if argv and os.path.basename(argv[0]) == "paraview-case.py" else []
    if not argv and os.environ.get("AGGLO_CASE"):
        argv = [os.environ["AGGLO_CASE"]]
    return argv


# Brewer's "Set1" and "Dark2" (qualitative), white left out; blue first, so that the largest
# fragment (id 0 at t = 0) does not take the red of the broken bonds
FRAGMENT_PALETTE = [(0.216, 0.494, 0.722), (0.894, 0.102, 0.110), (0.302, 0.686, 0.290), (0.596, 0.306, 0.639),
                    (1.000, 0.498, 0.000), (0.651, 0.337, 0.157), (0.969, 0.506, 0.749), (0.600, 0.600, 0.600),
                    (0.106, 0.620, 0.467), (0.851, 0.373, 0.008), (0.459, 0.439, 0.702), (0.906, 0.161, 0.541),
                    (0.400, 0.651, 0.118), (0.902, 0.671, 0.008), (0.651, 0.463, 0.114), (1.000, 1.000, 0.200)]


def categorical(lut, labels, colours):
    lut.InterpretValuesAsCategories = 1
    lut.Annotations = [x for i, label in enumerate(labels) for x in (str(i), label)]
    lut.IndexedColors = [c for rgb in colours for c in rgb]


def load_case(case_dir, resolution=(1280, 800), bonds_by="intact", render=True):
    """Builds the pipeline of a case and returns (view, time steps); RENDER False renders nothing."""
    case_dir = os.path.abspath(case_dir)
    files = [os.path.join(case_dir, name) for name in ("particles.pvd", "bonds.pvd")]
    for f in files:
        if not os.path.isfile(f):
            raise SystemExit("paraview-case: no %s (is %s an `agglo run` output folder?)" % (f, case_dir))
    particles = PVDReader(registrationName="particles.pvd", FileName=files[0])
    bonds = PVDReader(registrationName="bonds.pvd", FileName=files[1])
    t = particles.TimestepValues
    times = list(t) if hasattr(t, "__len__") else ([t] if t is not None else [0.0])

    # the specimen at t = 0 sets the camera, so that fragments thrown off stay in a fixed frame
    particles.UpdatePipeline(times[0])
    info = particles.GetDataInformation()
    x0, x1, y0, y1, z0, z1 = info.GetBounds()
    r_max = particles.PointData["radius"].GetRange()[1]
    size = max(x1 - x0, y1 - y0, z1 - z0) + 2.0 * r_max
    centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))

    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = list(resolution)
    view.OrientationAxesVisibility = 0
    view.Background = [1.0, 1.0, 1.0]
    try:  # ParaView >= 5.10 uses the palette's background unless told otherwise
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass

    spheres = Glyph(registrationName="spheres", Input=particles, GlyphType="Sphere")
    spheres.ScaleArray = ["POINTS", "radius"]
    spheres.ScaleFactor = 2.0  # the sphere glyph has radius 0.5
    spheres.GlyphMode = "All Points"
    spheres.OrientationArray = ["POINTS", "No orientation array"]
    spheres.GlyphType.ThetaResolution = 16
    spheres.GlyphType.PhiResolution = 12
    sphere_display = Show(spheres, view)
    ColorBy(sphere_display, ("POINTS", "fragment_id"))
    fragment_lut = GetColorTransferFunction("fragment_id")
    # fragment ids are small dense integers (0 = the largest at t = 0): one colour each, cycling a
    # qualitative palette, so that neighbouring ids differ; a continuous map past 2,000 of them
    particles.UpdatePipeline(times[-1])
    top = int(particles.PointData["fragment_id"].GetRange()[1])
    if 0 <= top < 2000:
        categorical(fragment_lut, [str(i) for i in range(top + 1)],
                    [FRAGMENT_PALETTE[i % len(FRAGMENT_PALETTE)] for i in range(top + 1)])
        sphere_display.SetScalarBarVisibility(view, False)  # a legend of every fragment says nothing
    else:
        fragment_lut.ApplyPreset("Turbo", True)
        fragment_lut.RescaleTransferFunction(0.0, float(top))
        sphere_display.SetScalarBarVisibility(view, True)

    bond_display = Show(bonds, view)
    bond_display.SetRepresentationType("Surface")
    bond_display.LineWidth = 2.0
    ColorBy(bond_display, ("CELLS", bonds_by))
    bond_lut = GetColorTransferFunction(bonds_by)
    if bonds_by == "intact":
        categorical(bond_lut, ["broken", "intact"], [(0.85, 0.15, 0.15), (0.45, 0.45, 0.45)])
    else:
        categorical(bond_lut, ["intact", "tensile", "shear"], [(0.45, 0.45, 0.45), (0.85, 0.15, 0.15),
                                                               (0.15, 0.35, 0.85)])
    bond_display.SetScalarBarVisibility(view, True)
    for lut, display in ((fragment_lut, sphere_display), (bond_lut, bond_display)):
        if display.IsScalarBarVisible(view):
            bar = GetScalarBar(lut, view)
            bar.TitleColor = bar.LabelColor = [0.0, 0.0, 0.0]  # on the white background
    GetScalarBar(bond_lut, view).Title = "bond" if bonds_by == "intact" else "bond failure"

    # the wall: the plane z = 0, two specimen sizes wide
    wall = Plane(registrationName="wall (z = 0)")
    wall.Origin = [centre[0] - 1.0 * size, centre[1] - 1.0 * size, 0.0]
    wall.Point1 = [centre[0] + 1.0 * size, centre[1] - 1.0 * size, 0.0]
    wall.Point2 = [centre[0] - 1.0 * size, centre[1] + 1.0 * size, 0.0]
    wall_display = Show(wall, view)
    wall_display.AmbientColor = wall_display.DiffuseColor = [0.8, 0.8, 0.75]
    wall_display.Opacity = 0.6

    # the last time step; moving the animation scene renders its views, so without rendering
    # (a state alone, possibly with no X server) the views are taken off the scene meanwhile
    scene = GetAnimationScene()
    views = list(scene.ViewModules)
    if not render:
        scene.ViewModules = []
    scene.UpdateAnimationUsingDataTimeSteps()
    scene.AnimationTime = times[-1]
    if not render:
        scene.ViewModules = views
    GetTimeKeeper().Time = times[-1]
    view.ViewTime = times[-1]

    # agglo render's oblique camera: 30 degree view angle, elevation 25, azimuth -35, the focal
    # point 0.6 sizes above the wall, the distance keeping 1.8 sizes (debris) in view
    aspect = float(resolution[0]) / resolution[1]
    focal = [centre[0], centre[1], 0.6 * size]
    distance = 0.9 * size / math.tan(math.radians(15.0)) * max(1.0, 1.6 / aspect)
    elevation, azimuth = math.radians(25.0), math.radians(-35.0)
    direction = [math.cos(elevation) * math.sin(azimuth), -math.cos(elevation) * math.cos(azimuth),
                 math.sin(elevation)]
    view.CameraFocalPoint = focal
    view.CameraPosition = [f + distance * d for f, d in zip(focal, direction)]
    view.CameraViewUp = [0.0, 0.0, 1.0]
    view.CameraViewAngle = 30.0
    view.CameraParallelProjection = 0
    SetActiveSource(particles)
    return view, times


def main(argv):
    args = parse(argv)
    try:
        w, h = (int(v) for v in args.resolution.lower().split("x"))
    except ValueError:
        raise SystemExit("paraview-case: --resolution %r: expected WIDTHxHEIGHT" % args.resolution)
    # Rendering needs an OpenGL context: on Linux Debian's ParaView gets it from an X server only,
    # so a state alone is written without rendering (it then needs no display)
    render = bool(args.screenshot or args.interact or
                  (not args.state and (os.environ.get("DISPLAY") or sys.platform != "linux")))
    view, times = load_case(args.case_dir, (w, h), args.bonds_by, render)
    if render:
        Render(view)
    if args.screenshot:
        SaveScreenshot(args.screenshot, view, ImageResolution=[w, h])
        print("paraview-case: wrote %s (t = %g s, %d steps)" % (args.screenshot, times[-1], len(times)))
    if args.state:
        SaveState(args.state)
        print("paraview-case: wrote %s" % args.state)
    if args.interact:
        Interact(view)
    elif not (args.screenshot or args.state):
        print("paraview-case: pipeline built (t = %g s); nothing saved" % times[-1])


argv = script_arguments()
if argv or __name__ == "__main__":
    main(argv)
