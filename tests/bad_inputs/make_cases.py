#!/usr/bin/env python3
"""Writes the bad-input corpus (one folder per case) that tests/bad_inputs.rs runs.

Each case is a faulty variant of control.xml; `expected` lists message fragments (the
first one is the fault's file:line where the format has lines), `args` extra CLI args.
The EXR cases need Mitsuba 3 (scripts/setup-mitsuba). Run from this folder:
    python3 make_cases.py
"""
import os, struct
import numpy as np
import mitsuba as mi

HEAD = '''<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="2"/></sampler>
        <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/><rfilter type="box"/></film>
    </sensor>
'''
LIGHT = '''    <shape type="sphere"><point name="center" x="0" y="3" z="2"/><float name="radius" value="0.5"/>
        <emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>
'''


def scene(body, light=True, head=HEAD):
    return head + (LIGHT if light else '') + body + '</scene>\n'


def case(name, files, expected, args=None):
    os.makedirs(name, exist_ok=True)
    for fn, content in files.items():
        mode = 'wb' if isinstance(content, bytes) else 'w'
        with open(os.path.join(name, fn), mode) as f:
            f.write(content)
    with open(os.path.join(name, 'expected'), 'w') as f:
        f.write('\n'.join(expected) + '\n')
    if args:
        with open(os.path.join(name, 'args'), 'w') as f:
            f.write('\n'.join(args) + '\n')


def line(xml, needle):
    return next(i + 1 for i, l in enumerate(xml.splitlines()) if needle in l)


def ply_header(nv, nf, fmt='ascii', extra=''):
    return ('ply\nformat %s 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\n%s'
            'element face %d\nproperty list uchar int vertex_indices\nend_header\n' % (fmt, nv, extra, nf))


QUAD_V = '-1 -1 0\n1 -1 0\n1 1 0\n-1 1 0\n'
QUAD_F = '3 0 1 2\n3 0 2 3\n'
PLY_SHAPE = '    <shape type="ply"><string name="filename" value="mesh.ply"/></shape>\n'

# The control: the same scene with a valid mesh renders (tests/bad_inputs.rs checks it).
with open('control.xml', 'w') as f:
    f.write(scene('    <shape type="rectangle"/>\n'))

x = scene(PLY_SHAPE)
# Truncated binary PLY: the header promises 4 vertices + 2 faces, the body stops early.
body = struct.pack('<9f', -1, -1, 0, 1, -1, 0, 1, 1, 0)[:20]
case('ply_truncated', {'scene.xml': x, 'mesh.ply': ply_header(4, 2, 'binary_little_endian').encode() + body},
     ['scene.xml:%d:' % line(x, 'mesh.ply'), 'mesh.ply', 'only 20 bytes follow the header'])
# Lying header: 10^12 vertices in a 100-byte file is an error, not an allocation.
case('ply_lying_header', {'scene.xml': x, 'mesh.ply': ply_header(10**12, 2) + QUAD_V + QUAD_F},
     ['scene.xml:%d:' % line(x, 'mesh.ply'), 'mesh.ply:3:', 'header claims 1000000000000 "vertex" elements'])
case('ply_nan_vertex', {'scene.xml': x, 'mesh.ply': ply_header(4, 2) + '-1 -1 0\n1 nan 0\n1 1 0\n-1 1 0\n' + QUAD_F},
     ['scene.xml:%d:' % line(x, 'mesh.ply'), 'mesh.ply', 'non-finite) vertex positions: vertex 1 is'])
xo = scene('    <shape type="obj"><string name="filename" value="mesh.obj"/></shape>\n')
case('obj_inf_vertex', {'scene.xml': xo, 'mesh.obj': 'v -1 -1 0\nv 1 -1 0\nv inf 1 0\nf 1 2 3\n'},
     ['scene.xml:%d:' % line(xo, 'mesh.obj'), 'mesh.obj', 'non-finite) vertex positions: vertex 2 is'])
case('ply_nan_uv', {'scene.xml': x, 'mesh.ply': ply_header(3, 1, extra='property float u\nproperty float v\n')
                    + '-1 -1 0 0 0\n1 -1 0 nan 0\n1 1 0 1 1\n3 0 1 2\n'},
     ['scene.xml:%d:' % line(x, 'mesh.ply'), 'mesh.ply', 'non-finite) texture coordinates: vertex 1 has uv'])
# Every triangle degenerate (collinear vertices).
case('degenerate_triangles', {'scene.xml': x, 'mesh.ply': ply_header(4, 2) + '0 0 0\n1 0 0\n2 0 0\n3 0 0\n3 0 1 2\n3 1 2 3\n'},
     ['scene.xml:%d:' % line(x, 'mesh.ply'), 'mesh.ply', 'all 2 triangles are degenerate'])
# Zero-area light: a rectangle emitter flattened by a zero scale.
xz = scene('''    <shape type="rectangle">
        <transform name="to_world"><scale x="0" y="1" z="1"/></transform>
        <emitter type="area"><rgb name="radiance" value="1"/></emitter>
    </shape>
''', light=False)
case('zero_area_light', {'scene.xml': xz},
     ['scene.xml:%d:' % line(xz, 'type="rectangle"'), 'surface area 0', 'expected a positive, finite area'])
xu = scene('    <shape type="sphere"><bsdf type="difuse"/></shape>\n')
case('unknown_plugin', {'scene.xml': xu},
     ['scene.xml:%d:' % line(xu, 'difuse'), 'unsupported bsdf plugin "difuse" (did you mean "diffuse"?)'])
xp = scene('    <shape type="sphere"><bsdf type="diffuse"><rgb name="reflectanse" value="0.5"/></bsdf></shape>\n')
case('misspelled_parameter', {'scene.xml': xp},
     ['scene.xml:%d:' % line(xp, 'reflectanse'), 'reflectanse', 'did you mean "reflectance"'])
xw = scene('    <shape type="sphere"><string name="radius" value="big"/></shape>\n')
case('wrong_type', {'scene.xml': xw},
     ['scene.xml:%d:' % line(xw, 'value="big"'), 'parameter "radius" must be a <float>, but a string was given'])
# Cyclic include: scene.xml -> a.xml -> b.xml -> a.xml.
xc = scene('    <include filename="a.xml"/>\n')
case('cyclic_include', {'scene.xml': xc,
                        'a.xml': '<scene version="3.0.0">\n    <include filename="b.xml"/>\n</scene>\n',
                        'b.xml': '<scene version="3.0.0">\n\n    <include filename="a.xml"/>\n</scene>\n'},
     ['b.xml:3:', 'cyclic <include>'])
xr = scene('    <shape type="sphere"><ref id="gold"/></shape>\n')
case('missing_ref', {'scene.xml': xr}, ['scene.xml:%d:' % line(xr, 'ref id'), 'no object has id "gold"'])
# Absurd resolutions: the memory estimate refuses them before anything is allocated.
xa = scene('', head=HEAD.replace('value="8"/><integer name="height" value="8"',
                                 'value="65536"/><integer name="height" value="65536"'))
case('absurd_resolution_xml', {'scene.xml': xa},
     ['scene.xml:%d:' % line(xa, 'hdrfilm'), '65536x65536 film needs about', 'expected a smaller resolution'])
case('absurd_resolution_cli', {'scene.xml': scene('')},
     ['65536x65536 film needs about', 'expected a smaller resolution'], args=['--res', '65536x65536'])
# Absurd spp: more than a u32 holds.
xs = scene('', head=HEAD.replace('name="sample_count" value="2"', 'name="sample_count" value="99999999999"'))
case('absurd_spp', {'scene.xml': xs},
     ['scene.xml:%d:' % line(xs, 'sample_count'), 'sample_count = 99999999999 is out of range (expected 1 to'])
case('absurd_spp_cli', {'scene.xml': scene('')}, ["'99999999999' for '--spp", 'is not in 0..=4294967295'],
     args=['--spp', '99999999999'])
# Unwritable output path (its folder does not exist): refused before loading or rendering.
case('unwritable_output', {'scene.xml': scene('')},
     ['no-such-folder/out.exr', 'output path is not writable', 'does not exist'],
     args=['-o', '{dir}/no-such-folder/out.exr'])
# Unwritable output folder that exists: /sys refuses new files even to root (EACCES, or
# EROFS where it is mounted read-only), so this holds in CI's root container too.
case('unwritable_output_folder', {'scene.xml': scene('')},
     ['/sys/ptlab-out.exr', 'output path is not writable'],
     args=['-o', '/sys/ptlab-out.exr'])

# Face indices past the vertex list (PLY: by face number; OBJ: by line).
case('ply_bad_index', {'scene.xml': x, 'mesh.ply': ply_header(3, 1) + '0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n'},
     ['scene.xml:%d:' % line(x, 'mesh.ply'), 'face 0 references vertex 7, but there are only 3 vertices'])
case('obj_bad_index', {'scene.xml': xo, 'mesh.obj': 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n'},
     ['scene.xml:%d:' % line(xo, 'mesh.obj'), 'mesh.obj:4:', 'face references vertex 9 but only 3 are defined'])
# Referenced files that are missing or are not what their extension says.
xm = scene('    <shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance">\n'
           '        <string name="filename" value="missing.png"/></texture></bsdf></shape>\n')
case('missing_texture', {'scene.xml': xm}, ['scene.xml:%d:' % line(xm, 'missing.png'), 'file "missing.png" not found'])
xf = scene('    <shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance">\n'
           '        <string name="filename" value="fake.png"/></texture></bsdf></shape>\n')
case('not_a_png', {'scene.xml': xf, 'fake.png': 'this is not a PNG file\n'},
     ['scene.xml:%d:' % line(xf, 'type="bitmap"'), 'fake.png', 'not a readable PNG'])
xi = scene('    <include filename="missing.xml"/>\n')
case('missing_include', {'scene.xml': xi}, ['scene.xml:%d:' % line(xi, 'missing.xml'), 'file "missing.xml" not found'])
# Malformed XML: an element left open is reported where the parser found the mismatch.
xx = scene('    <shape type="sphere"><bsdf type="diffuse">\n')
case('malformed_xml', {'scene.xml': xx}, ['scene.xml:%d:' % (line(xx, '</scene>')), 'malformed XML', "expected 'bsdf' tag"])

# Issue 19: nesting limits. 5000 BSDFs nested in each other (formerly a stack overflow):
# refused at the 65th level, the element's own line.
N = 5000
xd = scene('    <shape type="sphere">\n' + '<bsdf type="mask">' * N + '<bsdf type="diffuse"/>' + '</bsdf>' * N
           + '\n    </shape>\n')
case('deep_nesting', {'scene.xml': xd},
     ['scene.xml:%d:' % line(xd, 'type="mask"'), 'nested 65 elements deep', "more than ptlab's limit of 64"])
# A chain of 100 <ref>s, each mask referencing the previous one: flat XML, deep objects.
chain = '    <bsdf type="diffuse" id="m0"/>\n' + ''.join(
    '    <bsdf type="mask" id="m%d"><ref id="m%d"/></bsdf>\n' % (i, i - 1) for i in range(1, 100))
xch = scene(chain + '    <shape type="sphere"><ref id="m99"/></shape>\n')
case('ref_chain_too_deep', {'scene.xml': xch},
     ['scene.xml:%d:' % line(xch, 'id="m64"'), 'bsdf "mask" (id "m64")', "65 levels deep", "limit of 64"])
# A <ref> cycle (Mitsuba: "circular reference detected").
xcy = scene('    <bsdf type="mask" id="a"><ref id="b"/></bsdf>\n    <bsdf type="mask" id="b"><ref id="a"/></bsdf>\n'
            '    <shape type="sphere"><ref id="a"/></shape>\n')
case('ref_cycle', {'scene.xml': xcy},
     ['scene.xml:%d:' % line(xcy, 'id="b"><ref'), 'circular reference detected: a -> b -> a'])


# Issue 19: parameters outside their domain, each reported at the parameter's line.
def domain_case(name, body, needle, expected, light=True):
    xs_ = scene(body, light=light)
    case(name, {'scene.xml': xs_}, ['scene.xml:%d:' % line(xs_, needle)] + expected)


domain_case('negative_roughness',
            '    <shape type="sphere"><bsdf type="roughconductor"><float name="alpha" value="-0.1"/></bsdf></shape>\n',
            'value="-0.1"', ['parameter alpha = -0.1, outside its domain: expected a finite number ≥ 0'])
domain_case('ior_zero',
            '    <shape type="sphere"><bsdf type="dielectric"><float name="int_ior" value="0"/></bsdf></shape>\n',
            'int_ior', ['parameter int_ior = 0, outside its domain: expected a finite number > 0'])
domain_case('radiance_overflow',
            '    <shape type="sphere"><emitter type="area"><rgb name="radiance" value="1e39"/></emitter></shape>\n',
            '1e39', ['parameter radiance has a component 1e39 (it overflows single precision',
                     'expected a finite number ≥ 0'], light=False)
domain_case('negative_radiance',
            '    <shape type="sphere"><emitter type="area"><rgb name="radiance" value="1, -2, 1"/></emitter></shape>\n',
            '-2', ['parameter radiance has a component -2, outside its domain'], light=False)
domain_case('negative_radius', '    <shape type="sphere"><float name="radius" value="-1"/></shape>\n',
            'value="-1"', ['shape "sphere": parameter radius = -1, outside its domain: expected a finite number > 0'])
xfov = scene('', head=HEAD.replace('name="fov" value="40"', 'name="fov" value="180"'))
case('fov_180', {'scene.xml': xfov}, ['scene.xml:%d:' % line(xfov, 'fov'),
     'parameter fov = 180, outside its domain: expected a number in (0, 180)'])
domain_case('nan_center', '    <shape type="sphere"><point name="center" x="nan" y="0" z="0"/></shape>\n',
            'nan', ['parameter center has a component NaN, outside its domain: expected a finite number'])
# Issue 19: a render dominated by non-finite samples. Every value is inside its domain,
# but a point light of intensity 3e38 at 0.1 from a plane gives I/d² = 3e40, beyond f32:
# every lit sample is infinite; refused (nothing written) unless --allow-nonfinite
# (tests/bad_inputs.rs renders it so).
xnf = scene('    <emitter type="point"><point name="position" x="0" y="0" z="0.1"/>\n'
            '        <rgb name="intensity" value="3e38"/></emitter>\n'
            '    <shape type="rectangle"><transform name="to_world"><scale value="3"/></transform></shape>\n',
            light=False)
case('nonfinite_render', {'scene.xml': xnf},
     ['non-finite (NaN or infinite) radiance and were dropped', 'pass --allow-nonfinite'])

mi.set_variant('scalar_rgb')
os.makedirs('texture_nan', exist_ok=True)
a = np.full((4, 4, 3), 0.5, np.float32)
a[1, 2, 0] = np.nan
mi.Bitmap(a).write('texture_nan/tex.exr')
xt = scene('''    <shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance">
        <string name="filename" value="tex.exr"/></texture></bsdf></shape>
''')
case('texture_nan', {'scene.xml': xt},
     ['scene.xml:%d:' % line(xt, 'bitmap'), 'tex.exr', 'texel (2, 1)', 'expected finite texel values'])
os.makedirs('envmap_inf', exist_ok=True)
e = np.full((8, 16, 3), 1.0, np.float32)
e[3, 5, 1] = np.inf
mi.Bitmap(e).write('envmap_inf/env.exr')
xe = scene('    <emitter type="envmap"><string name="filename" value="env.exr"/></emitter>\n', light=False)
case('envmap_inf', {'scene.xml': xe}, ['scene.xml:%d:' % line(xe, 'envmap'), 'env.exr', 'texel (5, 3)', 'finite and non-negative'])
