"""Writes garments/{tshirt,skirt,trousers,dress}.json (GarmentCode form, cm) for a 1.72 m A-pose body.
Usage: python3 garments/make_garments.py garments"""
import json, sys, math

class P:
    """Panel: canonical CCW vertices (cm) + edges [(i, j, curvature, key, label)]."""
    def __init__(self, name, verts, edges, t, rot=(0, 0, 0), label=None):
        self.name, self.v, self.t, self.rot, self.label = name, [list(map(float, p)) for p in verts], list(map(float, t)), list(map(float, rot)), label
        self.e = [dict(i=i, j=j, c=c, key=k, label=l) for (i, j, c, k, l) in edges]

def rev_curv(c):
    if c is None: return None
    if c['type'] == 'quadratic':
        (u, v), = c['params']; return dict(type='quadratic', params=[[1 - u, -v]])
    if c['type'] == 'cubic':
        (u1, v1), (u2, v2) = c['params']; return dict(type='cubic', params=[[1 - u2, -v2], [1 - u1, -v1]])
    if c['type'] == 'circle':
        r, la, ri = c['params']; return dict(type='circle', params=[r, la, 1 - ri])

def mirror_curv(c):
    # reflecting x flips the relative v coordinate (n turns the other way) and arc side
    if c is None: return None
    if c['type'] == 'quadratic':
        (u, v), = c['params']; return dict(type='quadratic', params=[[u, -v]])
    if c['type'] == 'cubic':
        (u1, v1), (u2, v2) = c['params']; return dict(type='cubic', params=[[u1, -v1], [u2, -v2]])
    if c['type'] == 'circle':
        r, la, ri = c['params']; return dict(type='circle', params=[r, la, 1 - ri])

def reversed_loop(p, name, t=None, rot=None):
    q = P(name, p.v, [], t or p.t, rot or p.rot, p.label)
    q.e = [dict(i=e['j'], j=e['i'], c=rev_curv(e['c']), key=e['key'], label=e['label']) for e in reversed(p.e)]
    return q

def mirrored(p, name):
    """Reflect world x (vertices x -> -x, translation x -> -x, rz -> -rz, ry -> -ry) and reverse
    the loop so the right side still faces the same way."""
    q = P(name, [[-x, y] for x, y in p.v], [], [-p.t[0], p.t[1], p.t[2]], [p.rot[0], -p.rot[1], -p.rot[2]], p.label)
    q.e = [dict(i=e['i'], j=e['j'], c=mirror_curv(e['c']), key=e['key'], label=e['label']) for e in p.e]
    return reversed_loop(q, name)

def quad(u, v): return dict(type='quadratic', params=[[u, v]])
def cubic(a, b): return dict(type='cubic', params=[list(a), list(b)])
def arc(r, large, right): return dict(type='circle', params=[r, large, right])

def edge_index(p, key):
    for k, e in enumerate(p.e):
        if e['key'] == key: return k
    raise KeyError((p.name, key))

def write(path, panels, stitches):
    out = {"pattern": {"panels": {}, "stitches": [], "panel_order": [p.name for p in panels]},
           "properties": {"curvature_coords": "relative", "normalize_panel_translation": False,
                          "normalized_edge_loops": False, "units_in_meter": 100},
           "parameters": {}, "parameter_order": []}
    by = {p.name: p for p in panels}
    for p in panels:
        # shift vertices so the panel origin is its first vertex's bounding-box corner (translation carries the offset)
        minx = min(x for x, _ in p.v); miny = min(y for _, y in p.v)
        # with a rotation the offset must be rotated too; keep offsets only for unrotated panels
        if p.rot == [0.0, 0.0, 0.0]:
            verts = [[round(x - minx, 4), round(y - miny, 4)] for x, y in p.v]
            t = [round(p.t[0] + minx, 4), round(p.t[1] + miny, 4), p.t[2]]
        else:
            verts = [[round(x, 4), round(y, 4)] for x, y in p.v]; t = p.t
        edges = []
        for e in p.e:
            d = {"endpoints": [e['i'], e['j']]}
            if e['c'] is not None: d["curvature"] = e['c']
            if e['label']: d["label"] = e['label']
            edges.append(d)
        d = {"vertices": verts, "edges": edges, "translation": t, "rotation": p.rot}
        if p.label: d["label"] = p.label
        out["pattern"]["panels"][p.name] = d
    for a, ka, b, kb in stitches:
        out["pattern"]["stitches"].append([{"panel": a, "edge": edge_index(by[a], ka)}, {"panel": b, "edge": edge_index(by[b], kb)}])
    with open(path, 'w') as f:
        f.write(dump(out, 0) + "\n")

def dump(x, ind):
    """JSON with one vertex / edge / stitch per line."""
    pad = ' ' * (ind + 1)
    if isinstance(x, dict) and x and any(isinstance(v, (dict, list)) and len(json.dumps(v)) > 60 for v in x.values()):
        return '{\n' + ',\n'.join(pad + json.dumps(k) + ': ' + dump(v, ind + 1) for k, v in x.items()) + '\n' + ' ' * ind + '}'
    if isinstance(x, list) and x and len(json.dumps(x)) > 100:
        return '[\n' + ',\n'.join(pad + dump(v, ind + 1) for v in x) + '\n' + ' ' * ind + ']'
    return json.dumps(x)

def torso(name, y0, z, neck_dip, hem_half=26.0, hem_y=0.0):
    v = [(-hem_half, hem_y), (hem_half, hem_y), (26, 44), (19, 61), (8, 64), (-8, 64), (-19, 61), (-26, 44)]
    e = [(0, 1, None, 'hem', 'hem'), (1, 2, None, 'side_l', None), (2, 3, quad(0.5, 0.12), 'arm_l', None),
         (3, 4, None, 'shoulder_l', None), (4, 5, quad(0.5, neck_dip), 'collar', 'collar'),
         (5, 6, None, 'shoulder_r', None), (6, 7, quad(0.5, 0.12), 'arm_r', None), (7, 0, None, 'side_r', None)]
    return P(name, v, e, (0, y0, z), label='body')

def tshirt(path):
    f = torso('front', 80, 25, 0.9)
    b = reversed_loop(torso('back', 80, -20, 0.25), 'back')
    # left sleeve (+x): local x along the arm (down-out at 45 deg), y across it
    sv = [(0, 0), (22, 1.5), (22, 17.5), (0, 19)]
    se = [(0, 1, None, 'under', None), (1, 2, None, 'cuff', 'cuff'), (2, 3, None, 'top', None),
          (3, 0, quad(0.5, -0.15), 'cap', None)]
    slf = P('left_sleeve_f', sv, se, (17, 125, 17), (0, 0, -45), label='arm')
    slb = reversed_loop(P('left_sleeve_b', sv, se, (17, 125, -12), (0, 0, -45), label='arm'), 'left_sleeve_b')
    srf = mirrored(slf, 'right_sleeve_f')
    srb = mirrored(slb, 'right_sleeve_b')
    panels = [f, b, slf, slb, srf, srb]
    st = [('front', 'side_l', 'back', 'side_l'), ('front', 'side_r', 'back', 'side_r'),
          ('front', 'shoulder_l', 'back', 'shoulder_l'), ('front', 'shoulder_r', 'back', 'shoulder_r'),
          ('left_sleeve_f', 'under', 'left_sleeve_b', 'under'), ('left_sleeve_f', 'top', 'left_sleeve_b', 'top'),
          ('right_sleeve_f', 'under', 'right_sleeve_b', 'under'), ('right_sleeve_f', 'top', 'right_sleeve_b', 'top'),
          ('left_sleeve_f', 'cap', 'front', 'arm_l'), ('left_sleeve_b', 'cap', 'back', 'arm_l'),
          ('right_sleeve_f', 'cap', 'front', 'arm_r'), ('right_sleeve_b', 'cap', 'back', 'arm_r')]
    write(path, panels, st)

def skirt(path):
    # front: hem 68 cm wide (circular arc), waist 40 cm, 50 cm long; world y 52..102
    fv = [(-34, 0), (34, 0), (20, 50), (-20, 50)]
    fe = [(0, 1, arc(194.0, 0, 1), 'hem', 'hem'), (1, 2, None, 'side_l', None), (2, 3, None, 'waist', 'waist'),
          (3, 0, None, 'side_r', None)]
    f = P('skirt_front', fv, fe, (0, 52, 22), label='leg')
    # back: same plus two 3 cm waist darts, 10 cm deep
    bv = [(-34, 0), (34, 0), (20, 50), (9, 50), (7.5, 40), (6, 50), (-6, 50), (-7.5, 40), (-9, 50), (-20, 50)]
    be = [(0, 1, arc(194.0, 0, 1), 'hem', 'hem'), (1, 2, None, 'side_l', None), (2, 3, None, 'waist_l', 'waist'),
          (3, 4, None, 'dart_l_a', None), (4, 5, None, 'dart_l_b', None), (5, 6, None, 'waist_c', 'waist'),
          (6, 7, None, 'dart_r_a', None), (7, 8, None, 'dart_r_b', None), (8, 9, None, 'waist_r', 'waist'),
          (9, 0, None, 'side_r', None)]
    b = reversed_loop(P('skirt_back', bv, be, (0, 52, -17), label='leg'), 'skirt_back')
    st = [('skirt_front', 'side_l', 'skirt_back', 'side_l'), ('skirt_front', 'side_r', 'skirt_back', 'side_r'),
          ('skirt_back', 'dart_l_a', 'skirt_back', 'dart_l_b'), ('skirt_back', 'dart_r_a', 'skirt_back', 'dart_r_b')]
    write(path, [f, b], st)

def trousers(path):
    def leg(name, z, waist_y, crotch_x):
        v = [(13, 3), (29, 3), (25, 88), (21, waist_y), (1, waist_y), (crotch_x, 78)]
        e = [(0, 1, None, 'hem', 'hem'), (1, 2, None, 'out_lo', None), (2, 3, None, 'out_hi', None),
             (3, 4, None, 'waist', 'waist'), (4, 5, quad(0.7, 0.15), 'crotch', 'crotch'), (5, 0, None, 'inseam', None)]
        return P(name, v, e, (0, 0, z), label='leg')
    fl = leg('front_l', 20, 105, -2)
    bl = reversed_loop(leg('back_l', -17, 107, -6), 'back_l')
    fr = mirrored(fl, 'front_r')
    br = mirrored(bl, 'back_r')
    st = [('front_l', 'out_lo', 'back_l', 'out_lo'), ('front_l', 'out_hi', 'back_l', 'out_hi'),
          ('front_l', 'inseam', 'back_l', 'inseam'),
          ('front_r', 'out_lo', 'back_r', 'out_lo'), ('front_r', 'out_hi', 'back_r', 'out_hi'),
          ('front_r', 'inseam', 'back_r', 'inseam'),
          ('front_l', 'crotch', 'front_r', 'crotch'), ('back_l', 'crotch', 'back_r', 'crotch')]
    write(path, [fl, fr, bl, br], st)

def dress(path):
    def half(name, z, dip):
        v = [(-30, 45), (30, 45), (24, 88), (21, 105), (25, 124), (19, 141), (8, 144),
             (-8, 144), (-19, 141), (-25, 124), (-21, 105), (-24, 88)]
        e = [(0, 1, arc(160.0, 0, 1), 'hem', 'hem'), (1, 2, None, 's1_l', None), (2, 3, None, 's2_l', None),
             (3, 4, None, 's3_l', None), (4, 5, quad(0.5, 0.12), 'arm_l', 'armhole'), (5, 6, None, 'shoulder_l', None),
             (6, 7, quad(0.5, dip), 'collar', 'collar'), (7, 8, None, 'shoulder_r', None),
             (8, 9, quad(0.5, 0.12), 'arm_r', 'armhole'), (9, 10, None, 's3_r', None), (10, 11, None, 's2_r', None),
             (11, 0, None, 's1_r', None)]
        return P(name, v, e, (0, 0, z), label='body')
    f = half('front', 25, 0.7)
    b = reversed_loop(half('back', -20, 0.2), 'back')
    st = [('front', k, 'back', k) for k in ['s1_l', 's2_l', 's3_l', 'shoulder_l', 's1_r', 's2_r', 's3_r', 'shoulder_r']]
    write(path, [f, b], st)

d = sys.argv[1]
tshirt(d + '/tshirt.json'); skirt(d + '/skirt.json'); trousers(d + '/trousers.json'); dress(d + '/dress.json')
