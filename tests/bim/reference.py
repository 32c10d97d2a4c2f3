#!/usr/bin/env python3
"""IfcOpenShell's reading of an IFC file, as JSON on stdout (the reference
the tests compare swarmcast with):

    reference.py FILE.ifc [--circle-segments N]

{"schema": …, "errors": [what ifcopenshell.validate finds, EXPRESS where-rules
included], "products": {GlobalId: {"class", "name", "volume_m3" (IfcOpenShell's
triangulation, world coordinates, openings subtracted), "decomposes" (the
host's GlobalId for an aggregated part), "storey", "psets": {name: {property:
value}}, "quantities": {…}}}}

Geometry: IfcOpenShell's hybrid CGAL/OpenCASCADE kernel, circles as polygons
of N segments (default 36, as ifc-lite tessellates them), so that a round
extrusion is the same solid in both readers."""
import json
import sys

import ifcopenshell
import ifcopenshell.geom
import ifcopenshell.util.element
import ifcopenshell.util.shape
import ifcopenshell.util.unit
import ifcopenshell.validate


def main():
    path = sys.argv[1]
    f = ifcopenshell.open(path)
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(f, logger, express_rules=True)
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    segments = int(sys.argv[sys.argv.index("--circle-segments") + 1]) if "--circle-segments" in sys.argv else 36
    settings.set("circle-segments", segments)
    products = {}
    for p in f.by_type("IfcElement"):
        if p.is_a("IfcFeatureElementSubtraction"):
            continue
        entry = {"class": p.is_a(), "name": p.Name, "volume_m3": None}
        if p.Representation is not None:
            try:
                shape = ifcopenshell.geom.create_shape(settings, p, geometry_library="hybrid-cgal-simple-opencascade")
                # create_shape gives metres (IfcOpenShell converts to SI).
                entry["volume_m3"] = ifcopenshell.util.shape.get_volume(shape.geometry)
            except Exception as e:  # the reference cannot read it either
                entry["error"] = str(e)
        host = ifcopenshell.util.element.get_aggregate(p)
        entry["decomposes"] = host.GlobalId if host is not None and host.is_a("IfcElement") else None
        container = ifcopenshell.util.element.get_container(p)
        entry["storey"] = container.Name if container is not None else None
        entry["psets"] = ifcopenshell.util.element.get_psets(p, psets_only=True)
        entry["quantities"] = ifcopenshell.util.element.get_psets(p, qtos_only=True)
        for sets in (entry["psets"], entry["quantities"]):
            for props in sets.values():
                props.pop("id", None)
        products[p.GlobalId] = entry
    json.dump({"schema": f.schema, "errors": [str(s) for s in logger.statements], "products": products},
              sys.stdout, indent=1, sort_keys=True, default=str)


if __name__ == "__main__":
    main()
