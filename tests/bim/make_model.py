#!/usr/bin/env python3
"""Writes the IFC test model with IfcOpenShell's own API (the reference).

    make_model.py OUT.ifc [--schema IFC4|IFC2X3] [--unreadable] [--seed S]

Millimetre units; site → building → two storeys, each placement nested in the
one above. `--seed S` varies every size and position, turns the building
about z by an angle that is no multiple of 90°, and picks the length unit
(millimetre, metre or foot), so that readers are tried on models nobody
tuned them on.

The file depends only on the arguments: GlobalIds come from the seed's
random numbers and the header's time stamp is fixed (so the committed
`fixtures/ifc/sample.ifc`, this script without arguments, can be checked
against it). Elements: two walls (rectangle extrusions, one turned 90°), a gable wall
(an extrusion clipped by an inclined half-space), a slab
(arbitrary closed profile) with an opening through `IfcRelVoidsElement`, a
pad footing, a hollow beam (arbitrary profile with a void), a round column on the upper
storey, a freeform proxy (an `IfcTriangulatedFaceSet`, by default a twisted
blob), and a member placed by an `IfcMappedItem`. `--unreadable` adds a wall
whose body is a representation item no reader evaluates (an `IfcTextLiteral`)."""
import math
import random
import sys

import ifcopenshell
import ifcopenshell.api as api
import ifcopenshell.api.aggregate
import ifcopenshell.api.context
import ifcopenshell.api.feature
import ifcopenshell.api.root
import ifcopenshell.api.spatial
import ifcopenshell.api.owner
import ifcopenshell.api.owner.settings
import ifcopenshell.api.unit
import ifcopenshell.guid


def main():
    out = sys.argv[1]
    schema = sys.argv[sys.argv.index("--schema") + 1] if "--schema" in sys.argv else "IFC4"
    seed = int(sys.argv[sys.argv.index("--seed") + 1]) if "--seed" in sys.argv else None
    rng = random.Random(seed)
    guids = random.Random(f"guids {seed}")
    ifcopenshell.guid.new = lambda: ifcopenshell.guid.compress(f"{guids.getrandbits(128):032x}")

    def vary(x, spread=0.3):
        """x, or with a seed x times a factor in [1 - spread, 1 + spread]."""
        return x if seed is None else x * rng.uniform(1 - spread, 1 + spread)

    unit, scale = ("MILLIMETRE", 1.0) if seed is None else rng.choice(
        [("MILLIMETRE", 1.0), ("METRE", 1e-3), ("FOOT", 1 / 304.8)])
    turn = 0.0 if seed is None else rng.uniform(5, 85)

    def u(x):
        """A length given in millimetres, in the file's unit."""
        return float(x) * scale
    f = ifcopenshell.file(schema=schema)
    if schema == "IFC2X3":  # every rooted entity needs an owner history there
        user = api.owner.add_person_and_organisation(
            f, person=api.owner.add_person(f), organisation=api.owner.add_organisation(f)
        )
        application = api.owner.add_application(f)
        api.owner.settings.get_user = lambda _: user
        api.owner.settings.get_application = lambda _: application
    project = api.root.create_entity(f, ifc_class="IfcProject", name="swarmcast test")
    if unit == "FOOT":
        length_unit = api.unit.add_conversion_based_unit(f, name="foot")
    else:
        length_unit = api.unit.add_si_unit(f, unit_type="LENGTHUNIT", prefix="MILLI" if unit == "MILLIMETRE" else None)
    api.unit.assign_unit(f, units=[length_unit])
    model3d = api.context.add_context(f, context_type="Model")
    body = api.context.add_context(
        f, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW", parent=model3d
    )

    def point(*c):
        return f.createIfcCartesianPoint([u(x) for x in c])

    def direction(*c):
        return f.createIfcDirection([float(x) for x in c])

    def axis(origin, z=(0, 0, 1), x=(1, 0, 0)):
        return f.createIfcAxis2Placement3D(point(*origin), direction(*z), direction(*x))

    def placement(origin, rel_to=None, z=(0, 0, 1), x=(1, 0, 0)):
        return f.createIfcLocalPlacement(rel_to, axis(origin, z, x))

    site = api.root.create_entity(f, ifc_class="IfcSite", name="Site")
    building = api.root.create_entity(f, ifc_class="IfcBuilding", name="Building")
    ground = api.root.create_entity(f, ifc_class="IfcBuildingStorey", name="Ground floor")
    upper = api.root.create_entity(f, ifc_class="IfcBuildingStorey", name="First floor")
    api.aggregate.assign_object(f, relating_object=project, products=[site])
    api.aggregate.assign_object(f, relating_object=site, products=[building])
    api.aggregate.assign_object(f, relating_object=building, products=[ground, upper])
    site.ObjectPlacement = placement((1000, 2000, 0))
    building.ObjectPlacement = placement((vary(500), vary(-300), vary(100)), site.ObjectPlacement,
                                         x=(math.cos(math.radians(turn)), math.sin(math.radians(turn)), 0))
    ground.ObjectPlacement = placement((0, 0, 0), building.ObjectPlacement)
    upper.ObjectPlacement = placement((0, 0, 3000), building.ObjectPlacement)

    def shape(items, kind):
        return f.createIfcProductDefinitionShape(
            None, None, [f.createIfcShapeRepresentation(body, "Body", kind, items)]
        )

    def extrusion(profile, depth, origin=(0, 0, 0), z=(0, 0, 1), x=(1, 0, 0)):
        return f.createIfcExtrudedAreaSolid(profile, axis(origin, z, x), direction(0, 0, 1), u(depth))

    def rectangle(x, y):
        return f.createIfcRectangleProfileDef("AREA", None, f.createIfcAxis2Placement2D(f.createIfcCartesianPoint([0.0, 0.0])), u(x), u(y))

    def polyline(points):
        pts = [f.createIfcCartesianPoint([u(a), u(b)]) for a, b in points]
        return f.createIfcPolyline(pts + [pts[0]])

    def element(ifc_class, name, storey, origin, representation, z=(0, 0, 1), x=(1, 0, 0), predefined=None):
        e = api.root.create_entity(f, ifc_class=ifc_class, name=name, predefined_type=predefined)
        e.ObjectPlacement = placement(origin, storey.ObjectPlacement, z, x)
        e.Representation = representation
        api.spatial.assign_container(f, relating_structure=storey, products=[e])
        return e

    # Walls: 5.0 × 0.2 × 2.8 m and 3.6 × 0.25 × 2.8 m, the second turned 90° about z.
    length, depth, height = vary(5000), vary(3600), vary(2800, 0.1)
    thick = vary(200, 0.2)
    element("IfcWall", "Wall south", ground, (0, 0, 0),
            shape([extrusion(rectangle(length, thick), height, origin=(length / 2, thick / 2, 0))], "SweptSolid"))
    element("IfcWall", "Wall east", ground, (length, 0, 0),
            shape([extrusion(rectangle(depth, 1.25 * thick), height, origin=(depth / 2, -0.625 * thick, 0))],
                  "SweptSolid"), x=(0, 1, 0))

    # Gable wall: a 3.6 m wall clipped by an inclined plane (an
    # IfcBooleanClippingResult with a half-space), on the west side.
    gable_height = vary(3400, 0.1)
    full = extrusion(rectangle(depth, 1.25 * thick), gable_height, origin=(depth / 2, 0.625 * thick, 0))
    slope = f.createIfcPlane(axis((depth / 2, 0, 0.75 * gable_height), z=(vary(0.35), 0, 1)))
    clipped = f.createIfcBooleanClippingResult("DIFFERENCE", full, f.createIfcHalfSpaceSolid(slope, False))
    element("IfcWall", "Gable wall", ground, (0, 0, 0), shape([clipped], "Clipping"), x=(0, 1, 0))

    # Slab: an L-shaped arbitrary profile, 250 mm thick, with a 1.2 × 0.8 m opening.
    slab_thick = vary(250, 0.2)
    slab_profile = f.createIfcArbitraryClosedProfileDef(
        "AREA", None, polyline([(0, 0), (length, 0), (length, depth), (length / 2, depth), (length / 2, depth * 5 / 9),
                                (0, depth * 5 / 9)])
    )
    slab = element("IfcSlab", "Floor slab", upper, (0, 0, -slab_thick),
                   shape([extrusion(slab_profile, slab_thick)], "SweptSolid"))
    opening = api.root.create_entity(f, ifc_class="IfcOpeningElement", name="Stair opening")
    opening.ObjectPlacement = placement((0.6 * length, vary(500), -100), slab.ObjectPlacement)
    hole_x, hole_y = vary(1200), vary(800)
    opening.Representation = shape([extrusion(rectangle(hole_x, hole_y), slab_thick + 200, origin=(hole_x / 2, hole_y / 2, 0))],
                                   "SweptSolid")
    api.feature.add_feature(f, feature=opening, element=slab)

    # Beam: a hollow box section (arbitrary profile with a void), 4.0 m along x.
    bw, bh, web = vary(150, 0.2), vary(200, 0.2), vary(50, 0.2)
    outer = polyline([(-bw, -bh), (bw, -bh), (bw, bh), (-bw, bh)])
    inner = polyline([(web - bw, web - bh), (bw - web, web - bh), (bw - web, bh - web), (web - bw, bh - web)])
    hollow = f.createIfcArbitraryProfileDefWithVoids("AREA", None, outer, [inner])
    element("IfcBeam", "Box beam", upper, (vary(500), vary(2600, 0.1), -slab_thick - 2 * bh),
            shape([extrusion(hollow, 0.8 * length, z=(1, 0, 0), x=(0, 1, 0))], "SweptSolid"))

    # Column: round, radius 200 mm, 3.0 m tall, on the upper storey.
    circle = f.createIfcCircleProfileDef("AREA", None, f.createIfcAxis2Placement2D(f.createIfcCartesianPoint([0.0, 0.0])), u(vary(200)))
    element("IfcColumn", "Round column Ø400", upper, (0.8 * length, vary(1500, 0.2), 0),
            shape([extrusion(circle, vary(3000, 0.2))], "SweptSolid"))

    # Freeform: a twisted, bulging blob as a triangulated face set.
    vertices, faces = blob(vary(1.0), vary(1.0), vary(0.9))
    if schema == "IFC2X3":  # no tessellated items there: a faceted B-rep
        tfs = brep(f, vertices, faces, scale)
    else:
        coords = f.createIfcCartesianPointList3D([[u(c) for c in v] for v in vertices])
        tfs = f.createIfcTriangulatedFaceSet(coords, None, True, [[i + 1 for i in t] for t in faces], None)
    element("IfcBuildingElementProxy", "Freeform node", ground, (1500, 800, 0),
            shape([tfs], "Tessellation" if schema != "IFC2X3" else "Brep"))

    # Footing under the round column: a 1.2 × 1.2 × 0.5 m pad.
    element("IfcFooting", "Pad footing", ground, (0.8 * length, vary(1500, 0.2), -500),
            shape([extrusion(rectangle(vary(1200), vary(1200)), 500)], "SweptSolid"), predefined="PAD_FOOTING")

    # Member: a mapped item of a 0.2 × 0.2 × 2.4 m post, moved by its operator.
    post = f.createIfcRepresentationMap(axis((0, 0, 0)), f.createIfcShapeRepresentation(
        body, "Body", "SweptSolid", [extrusion(rectangle(vary(200), vary(200)), vary(2400, 0.2))]))
    operator = f.createIfcCartesianTransformationOperator3D(None, None, point(vary(300), vary(200), 0), None, None)
    element("IfcMember", "Mapped post", upper, (300, 300, 0),
            shape([f.createIfcMappedItem(post, operator)], "MappedRepresentation"))

    if "--unreadable" in sys.argv:
        text = f.createIfcTextLiteral("not a solid", axis((0, 0, 0)), "RIGHT")
        element("IfcWall", "Wall of text", ground, (0, 3000, 0), shape([text], "Annotation2D"))

    f.header.file_name.time_stamp = "2026-01-01T00:00:00"
    for history in f.by_type("IfcOwnerHistory"):
        history.CreationDate = history.LastModifiedDate = 1767225600
    f.write(out)


def blob(size=1.0, bulge=1.0, twist_turns=0.9):
    """A closed, twisted, bulging tube (mm): 24 × 16 quads, capped."""
    rings, around = 16, 24
    vertices = []
    for i in range(rings + 1):
        t = i / rings
        z = 2400.0 * t * size
        r = (350.0 + 180.0 * bulge * math.sin(math.pi * t) + 60.0 * math.sin(3 * math.pi * t)) * size
        twist = twist_turns * t
        for j in range(around):
            a = 2 * math.pi * j / around + twist
            k = 1.0 + 0.35 * math.cos(2 * (a - twist))
            vertices.append((r * k * math.cos(a) + 300.0 * size * t * t, r * math.sin(a) / k * 0.8, z))
    faces = []
    for i in range(rings):
        for j in range(around):
            a, b = i * around + j, i * around + (j + 1) % around
            c, d = a + around, b + around
            faces += [(a, b, d), (a, d, c)]
    bottom, top = len(vertices), len(vertices) + 1
    vertices += [(0.0, 0.0, 0.0), (300.0 * size, 0.0, 2400.0 * size)]
    for j in range(around):
        faces.append((bottom, (j + 1) % around, j))
        faces.append((top, rings * around + j, rings * around + (j + 1) % around))
    return vertices, faces


def brep(f, vertices, faces, scale):
    points = [f.createIfcCartesianPoint([float(c) * scale for c in v]) for v in vertices]
    ifc_faces = [f.createIfcFace([f.createIfcFaceOuterBound(f.createIfcPolyLoop([points[i] for i in t]), True)]) for t in faces]
    return f.createIfcFacetedBrep(f.createIfcClosedShell(ifc_faces))


if __name__ == "__main__":
    main()
