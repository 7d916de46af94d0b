"""RFC 7946 rules checked without the code under test (the shoelace formula for winding)."""
import numpy as np


def signed_area(ring) -> float:
    """Shoelace: > 0 counterclockwise."""
    p = np.asarray(ring, float)
    return 0.5 * float(np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]))


def rfc7946_problems(doc: dict) -> list[str]:
    """The rules of RFC 7946 sections 3.1.1, 3.1.6 and 4 for [lon, lat] positions."""
    out = []
    for f in doc['features']:
        geom = f['geometry']
        polys = [geom['coordinates']] if geom['type'] == 'Polygon' else []
        lines = [geom['coordinates']] if geom['type'] == 'LineString' else []
        for poly in polys:
            for k, ring in enumerate(poly):
                if ring[0] != ring[-1]:
                    out.append('ring not closed')
                if len(ring) < 4:
                    out.append('ring of fewer than 4 positions')
                a = signed_area(ring)
                if (k == 0 and a <= 0) or (k > 0 and a >= 0):
                    out.append(f'ring {k} wound the wrong way ({a})')
            lines += poly
        for line in lines:
            arr = np.asarray(line)
            if not (np.all(np.abs(arr[:, 0]) <= 180) and np.all(np.abs(arr[:, 1]) <= 90)):
                out.append('position out of range')
    return out
