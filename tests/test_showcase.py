"""The showcase renders what it claims: shadows, mirror reflections and refraction.

The checks compare the image with independent, analytic computations per
pixel (not with a stored image), so they fail if a shadow, a reflection or a
refraction is in the wrong place.
"""

import numpy as np
import pytest

from whitted.tracer import render
from whitted.tracer.camera import rays_through
from whitted.tracer.intersect import nearest_hits, surface_geometry
from whitted.tracer.scene import build_render_scene


WIDTH = 160


@pytest.fixture(scope="module")
def showcase(showcase):
    """The shared compile at this module's width."""
    return showcase.with_settings(width=WIDTH)


def pixel_rays(scene):
    s = scene.settings
    y, x = np.mgrid[0 : s.height, 0 : s.width]
    return rays_through(scene, x.ravel() + 0.5, y.ravel() + 0.5)


def segment_hits_sphere(points, target, center, radius):
    """Does the segment from each point to ``target`` cross the sphere? ``(N,)``."""
    d = target - points
    length = np.linalg.norm(d, axis=1)
    d = d / length[:, None]
    oc = points - center
    b = np.einsum("nk,nk->n", oc, d)
    c = np.einsum("nk,nk->n", oc, oc) - radius**2
    disc = b * b - c
    root = np.sqrt(np.maximum(disc, 0))
    t0, t1 = -b - root, -b + root
    return (disc > 0) & (((t0 > 1e-6) & (t0 < length)) | ((t1 > 1e-6) & (t1 < length)))


def test_floor_shading_and_shadows_match_an_analytic_oracle(showcase):
    scene = showcase.with_settings(max_depth=1)
    image = render(scene, progress=False).image.reshape(-1, 3)
    rs = build_render_scene(scene, camera_relative=False)
    origins, directions = pixel_rays(rs)
    hits = nearest_hits(rs, origins, directions)
    first_plane = rs.kind_offsets["planes"]
    floor = hits.primitive >= first_plane
    assert floor.mean() > 0.25
    points, _ = surface_geometry(rs, origins[floor], directions[floor], type(hits)(hits.t[floor], hits.primitive[floor]))
    material = scene.planes.material[hits.primitive[floor] - first_plane]
    od = scene.materials.diffuse_color[material]
    expected = scene.materials.ka[material][:, None] * np.array(scene.settings.ambient) * od
    shadowed_somewhere = np.zeros(len(points), bool)
    for position, color in zip(scene.lights.position, scene.lights.color):
        to_light = position - points
        n_dot_l = to_light[:, 1] / np.linalg.norm(to_light, axis=1)  # the floor's normal is +Y
        blocked = np.zeros(len(points), bool)
        for center, radius in zip(scene.spheres.center, scene.spheres.radius):
            blocked |= segment_hits_sphere(points, position, center, radius)
        shadowed_somewhere |= blocked
        lit = ~blocked & (n_dot_l > 0)
        expected[lit] += color * scene.materials.kd[material][lit, None] * od[lit] * n_dot_l[lit, None]
    assert shadowed_somewhere.sum() > 50  # the scene really has shadows on the floor
    np.testing.assert_allclose(image[floor], expected, atol=1e-9)


def tile_colour(points, scene):
    """Which tile colour (0 red, 1 yellow) lies under floor points, from the IR itself."""
    planes = scene.planes
    local = points[:, None, :] - planes.center[None]
    a = np.einsum("npk,pk->np", local, planes.half_u) / np.einsum("pk,pk->p", planes.half_u, planes.half_u)
    b = np.einsum("npk,pk->np", local, planes.half_v) / np.einsum("pk,pk->p", planes.half_v, planes.half_v)
    inside = (np.abs(a) <= 1) & (np.abs(b) <= 1)
    tile = np.where(inside.any(axis=1), inside.argmax(axis=1), -1)
    names = np.array(scene.materials.names)[planes.material]
    return np.where(tile < 0, -1, np.where(np.char.endswith(names[tile], "Red"), 0, 1))


def test_mirror_sphere_shows_the_checker_it_faces(showcase):
    scene = showcase.with_settings(max_depth=2)
    image = render(scene, progress=False).image.reshape(-1, 3)
    rs = build_render_scene(scene, camera_relative=False)
    origins, directions = pixel_rays(rs)
    hits = nearest_hits(rs, origins, directions)
    mirror = int(np.flatnonzero(np.char.endswith(np.array(scene.prim_paths)[scene.spheres.prim], "MirrorSphere"))[0])
    on_mirror = hits.primitive == mirror
    points, normals = surface_geometry(rs, origins[on_mirror], directions[on_mirror], type(hits)(hits.t[on_mirror], hits.primitive[on_mirror]))
    d = directions[on_mirror]
    r = d - 2 * np.einsum("nk,nk->n", d, normals)[:, None] * normals
    down = r[:, 1] < -0.05
    t = -points[down, 1] / r[down, 1]
    floor_points = points[down] + t[:, None] * r[down]
    colour = tile_colour(floor_points, scene)
    pixels = image[on_mirror][down]
    # Away from tile edges, a red tile gives a red-dominated pixel and a yellow one a green-rich one.
    blockers = np.zeros(len(floor_points), bool)
    for center, radius in zip(scene.spheres.center, scene.spheres.radius):
        blockers |= segment_hits_sphere(points[down], floor_points, center, radius)
    clear = (colour >= 0) & ~blockers
    assert clear.sum() > 40
    red_like = pixels[:, 1] < 0.55 * pixels[:, 0]
    agreement = np.mean(red_like[clear] == (colour[clear] == 0))
    assert agreement > 0.9


def test_glass_sphere_shows_the_floor_upside_down(showcase):
    rs1 = build_render_scene(showcase, camera_relative=False)
    origins, directions = pixel_rays(rs1)
    hits = nearest_hits(rs1, origins, directions)
    glass = int(np.flatnonzero(np.char.endswith(np.array(showcase.prim_paths)[showcase.spheres.prim], "GlassSphere"))[0])
    on_glass = (hits.primitive == glass).reshape(showcase.settings.height, WIDTH)
    rows = np.flatnonzero(on_glass.any(axis=1))
    upper = on_glass.copy()
    upper[rows[len(rows) // 2] :] = False  # the upper half of the sphere's disc
    deep = render(showcase, progress=False).image
    flat = render(showcase.with_settings(max_depth=1), progress=False).image
    top_deep, top_flat = deep[upper], flat[upper]
    # Through the glass the upper half shows floor tiles: strongly coloured, red and yellow both.
    saturation = lambda p: p.max(axis=1) - p.min(axis=1)  # noqa: E731
    assert np.mean(saturation(top_deep) > 0.25) > 0.5
    assert np.mean(saturation(top_flat) > 0.25) < 0.05
    red = top_deep[:, 1] < 0.55 * top_deep[:, 0]
    assert 0.1 < red.mean() < 0.9
