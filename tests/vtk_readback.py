"""Reads gepdem's VTK output with VTK itself (python3-vtk9), as ParaView would,
and prints a JSON summary for tests/vtk_readback.rs to check."""
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import vtk

vtk_dir = Path(sys.argv[1])
summary = {}
for kind in ("particles", "bonds"):
    entries = ET.parse(vtk_dir / f"{kind}.pvd").getroot().find("Collection").findall("DataSet")
    frames = []
    for e in entries:
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(str(vtk_dir / e.get("file")))
        reader.Update()
        if reader.GetErrorCode() != 0:
            raise SystemExit(f"VTK could not read {e.get('file')}")
        poly = reader.GetOutput()
        data = poly.GetPointData() if kind == "particles" else poly.GetCellData()
        arrays = {}
        for k in range(data.GetNumberOfArrays()):
            a = data.GetArray(k)
            lo, hi = a.GetRange(0 if a.GetNumberOfComponents() == 1 else -1)
            arrays[a.GetName()] = {
                "components": a.GetNumberOfComponents(),
                "tuples": a.GetNumberOfTuples(),
                "min": lo,
                "max": hi,
            }
        bounds = poly.GetBounds()
        frames.append({
            "time_s": float(e.get("timestep")),
            "points": poly.GetNumberOfPoints(),
            "verts": poly.GetNumberOfVerts(),
            "lines": poly.GetNumberOfLines(),
            "x_range_m": [bounds[0], bounds[1]],
            "arrays": arrays,
        })
    summary[kind] = frames
print(json.dumps(summary))
