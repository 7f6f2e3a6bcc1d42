#!/usr/bin/env python3
"""Builds the fuzz targets' seed corpus (fuzz/seeds/TARGET/) from the real
DEMs in ../shared/data and the examples: small files as they are, crops
and truncated pieces of the big ones. Run from the repository root; the
output is committed (keep it well under 2 MB)."""

import json
import pathlib
import struct

root = pathlib.Path(__file__).resolve().parent.parent
data = root.parent / "shared" / "data"
seeds = root / "fuzz" / "seeds"


def put(target, name, content):
    d = seeds / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(content if isinstance(content, bytes) else content.encode())


def asc_crop(path, cols, rows, col0=0, row0=0):
    """A window of an ESRI ASCII grid, with its header adjusted."""
    lines = path.read_text().split("\n")
    header = {}
    body = []
    for line in lines:
        parts = line.split()
        if len(parts) == 2 and not parts[0].lstrip("-").replace(".", "").isdigit():
            header[parts[0].lower()] = parts[1]
        elif parts:
            body.append(parts)
    cell = float(header["cellsize"])
    nrows = int(header["nrows"])
    # File rows run north first: the window's south edge is row0 + rows.
    yll = float(header["yllcorner"]) + (nrows - row0 - rows) * cell
    xll = float(header["xllcorner"]) + col0 * cell
    out = [f"ncols {cols}", f"nrows {rows}", f"xllcorner {xll}", f"yllcorner {yll}",
           f"cellsize {header['cellsize']}"]
    if "nodata_value" in header:
        out.append(f"NODATA_value {header['nodata_value']}")
    for r in body[row0:row0 + rows]:
        out.append(" ".join(r[col0:col0 + cols]))
    return "\n".join(out) + "\n"


def main():
    # GeoTIFF: the small file whole, the head (header, IFD, GeoKeys) of the big one.
    put("geotiff", "olinda.tif", (data / "olinda_dem_utm25s.tif").read_bytes())
    put("geotiff", "christmas-head.tif", (data / "ChrismasTerrain.tif").read_bytes()[:16384])

    # ESRI ASCII: NODATA-masked grid whole, crops of the two others.
    put("asc", "hugo_site.asc", (data / "hugo_site.asc").read_bytes())
    put("asc", "jacksboro-utm-crop.asc", asc_crop(data / "jacksboro_fault_dem_utm16n_90m.asc", 12, 10, 100, 100))
    put("asc", "jacksboro-deg-crop.asc", asc_crop(data / "jacksboro_fault_dem.asc", 8, 6, 50, 50))

    # SRTM: a corner byte, then the first file rows of a tile, big-endian i16,
    # from real heights (the target pads the rest with voids).
    grid = asc_crop(data / "jacksboro_fault_dem_utm16n_90m.asc", 300, 2, 0, 0).split("\n")[6:8]
    heights = [round(float(v)) for row in grid for v in row.split()]
    put("hgt", "jacksboro-rows.bin", bytes([186]) + b"".join(struct.pack(">h", h) for h in heights))
    put("hgt", "void-run.bin", bytes([6]) + struct.pack(">h", 500) + b"\x80\x00" * 64 + struct.pack(">h", 700))

    # WKT: the two .prj files and an ESRI-style one.
    put("wkt", "jacksboro.prj", (data / "jacksboro_fault_dem.prj").read_bytes())
    put("wkt", "jacksboro-utm16n.prj", (data / "jacksboro_fault_dem_utm16n_90m.prj").read_bytes())
    put("wkt", "esri-mga48.prj",
        'PROJCS["GDA_1994_MGA_Zone_48",GEOGCS["GCS_GDA_1994",DATUM["D_GDA_1994",'
        'SPHEROID["GRS_1980",6378137.0,298.257222101]],PRIMEM["Greenwich",0.0],'
        'UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],'
        'PARAMETER["False_Easting",500000.0],PARAMETER["False_Northing",10000000.0],'
        'PARAMETER["Central_Meridian",105.0],PARAMETER["Scale_Factor",0.9996],'
        'PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]')

    # Scenarios over the built-in paper terrain.
    paper = json.loads((root / "examples" / "paper-s1.scenario.json").read_text())
    put("scenario", "paper-s1.json", json.dumps(paper))
    agl = dict(paper, altitude={"reference": "above_ground", "min": 20.0, "max": 120.0}, waypoints=3,
               obstacles=[{"type": "sphere", "center": [300.0, 300.0, 150.0], "radius": 30.0}])
    put("scenario", "agl-sphere.json", json.dumps(agl))
    spso = dict(paper, objective={"profile": "spso"}, encoding="spherical", obstacles=[])
    put("scenario", "spso-spherical.json", json.dumps(spso))


if __name__ == "__main__":
    main()
