#!/usr/bin/env python3
"""More IFC shapes for scripts/ifc-sweep (not the test model): I, rectangle-hollow
(with fillets), circle-hollow, L, T and U profiles, a polygonal face set, a
revolved solid and a representation of two items, millimetres.

    make_profiles.py OUT.ifc"""
import sys, math, ifcopenshell, ifcopenshell.api as api
import ifcopenshell.api.root, ifcopenshell.api.unit, ifcopenshell.api.context, ifcopenshell.api.aggregate, ifcopenshell.api.spatial
f = ifcopenshell.file(schema="IFC4")
project = api.root.create_entity(f, ifc_class="IfcProject", name="more")
api.unit.assign_unit(f, units=[api.unit.add_si_unit(f, unit_type="LENGTHUNIT", prefix="MILLI")])
m3 = api.context.add_context(f, context_type="Model")
body = api.context.add_context(f, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW", parent=m3)
site = api.root.create_entity(f, ifc_class="IfcSite", name="S"); b = api.root.create_entity(f, ifc_class="IfcBuilding", name="B"); st = api.root.create_entity(f, ifc_class="IfcBuildingStorey", name="L0")
api.aggregate.assign_object(f, relating_object=project, products=[site]); api.aggregate.assign_object(f, relating_object=site, products=[b]); api.aggregate.assign_object(f, relating_object=b, products=[st])
P = lambda *c: f.createIfcCartesianPoint([float(x) for x in c]); D = lambda *c: f.createIfcDirection([float(x) for x in c])
A3 = lambda o, z=(0,0,1), x=(1,0,0): f.createIfcAxis2Placement3D(P(*o), D(*z), D(*x))
A2 = f.createIfcAxis2Placement2D(f.createIfcCartesianPoint([0.0, 0.0]))
def el(cls, name, x, items, kind):
    e = api.root.create_entity(f, ifc_class=cls, name=name)
    e.ObjectPlacement = f.createIfcLocalPlacement(None, A3((x, 0, 0)))
    e.Representation = f.createIfcProductDefinitionShape(None, None, [f.createIfcShapeRepresentation(body, "Body", kind, items)])
    api.spatial.assign_container(f, relating_structure=st, products=[e])
ext = lambda prof, d, z=(0,0,1), x=(1,0,0): f.createIfcExtrudedAreaSolid(prof, A3((0,0,0), z, x), D(0,0,1), float(d))
el("IfcBeam", "I beam", 0, [ext(f.createIfcIShapeProfileDef("AREA", None, A2, 200., 400., 10., 16., 12., None, None), 5000, (1,0,0), (0,1,0))], "SweptSolid")
el("IfcColumn", "RHS column", 1000, [ext(f.createIfcRectangleHollowProfileDef("AREA", None, A2, 300., 200., 12., 20., 10.), 3000)], "SweptSolid")
el("IfcColumn", "CHS column", 2000, [ext(f.createIfcCircleHollowProfileDef("AREA", None, A2, 150., 10.), 3000)], "SweptSolid")
el("IfcMember", "L angle", 3000, [ext(f.createIfcLShapeProfileDef("AREA", None, A2, 100., 80., 10., None, None, None), 2000)], "SweptSolid")
el("IfcMember", "T section", 4000, [ext(f.createIfcTShapeProfileDef("AREA", None, A2, 200., 150., 12., 15., None, None, None, None, None), 2000)], "SweptSolid")
el("IfcMember", "U channel", 5000, [ext(f.createIfcUShapeProfileDef("AREA", None, A2, 200., 80., 8., 11., None, None, None), 2000)], "SweptSolid")
# polygonal face set: a cube with quads
pts = f.createIfcCartesianPointList3D([[0.,0.,0.],[500.,0.,0.],[500.,500.,0.],[0.,500.,0.],[0.,0.,700.],[500.,0.,700.],[500.,500.,700.],[0.,500.,700.]])
faces = [f.createIfcIndexedPolygonalFace(q) for q in [(1,4,3,2),(5,6,7,8),(1,2,6,5),(2,3,7,6),(3,4,8,7),(4,1,5,8)]]
el("IfcBuildingElementProxy", "Polygonal box", 6000, [f.createIfcPolygonalFaceSet(pts, True, faces, None)], "Tessellation")
# revolved: a ring by revolving a rectangle 360 about an axis
prof = f.createIfcRectangleProfileDef("AREA", None, f.createIfcAxis2Placement2D(f.createIfcCartesianPoint([600.0, 0.0])), 100., 200.)
rev = f.createIfcRevolvedAreaSolid(prof, A3((0,0,0)), f.createIfcAxis1Placement(P(0,0,0), D(0,1,0)), 2*math.pi)
el("IfcBuildingElementProxy", "Revolved ring", 8000, [rev], "SweptSolid")
# two items in one representation
el("IfcFooting", "Two blocks", 10000, [ext(f.createIfcRectangleProfileDef("AREA", None, A2, 400., 400.), 300), f.createIfcExtrudedAreaSolid(f.createIfcRectangleProfileDef("AREA", None, A2, 200., 200.), A3((0,0,300)), D(0,0,1), 500.)], "SweptSolid")
f.write(sys.argv[1])
