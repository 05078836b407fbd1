"""The compiler's fast paths give what the general ones give.

A big scene compiles through shortcuts (one ``UsdGeom.XformCache`` per
compile, an affine check and a similarity scale that skip NumPy's general
path for plain transforms). Each is checked here against the per-prim,
general computation it replaces, on small scenes with the cases the
compiler supports: nested and reset transforms, references, instanced and
inherited prims, invisible prims and a failing xform op.
"""


import numpy as np
import pytest
from pxr import Usd, UsdGeom

from whitted.compiler import compile_file
from whitted.compiler.diagnostics import Collector
from whitted.core.scene_rules import sphere_scale
from whitted.compiler.transforms import _affine_problem, world_matrix
from whitted.core.affine import SINGULAR_RTOL, affine_problem, similarity_scale



def _rotation(axis: int, degrees: float) -> np.ndarray:
    a, b = [i for i in range(3) if i != axis]
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    m = np.eye(4)
    m[a, a], m[a, b], m[b, a], m[b, b] = c, -s, s, c
    return m


def _matrices() -> dict[str, np.ndarray]:
    translate = np.eye(4)
    translate[:3, 3] = (1.5, -2.0, 3.25)
    near_singular = np.diag([1.0, 1.0, SINGULAR_RTOL, 1.0])
    projective = np.eye(4)
    projective[3, 2] = 0.5
    almost_affine = np.eye(4)
    almost_affine[3, 0] = 1e-12  # np.allclose calls it affine; the shortcut must defer to it
    nan = np.eye(4)
    nan[0, 3] = np.nan
    inf = np.eye(4)
    inf[1, 1] = np.inf
    return {
        "identity": np.eye(4),
        "translate": translate,
        "rotate": _rotation(1, 37.0) @ translate,
        "uniform scale": np.diag([2.5, 2.5, 2.5, 1.0]) @ _rotation(0, 80.0),
        "reflection": np.diag([-1.0, 1.0, 1.0, 1.0]),
        "non-uniform scale": np.diag([1.0, 3.0, 0.5, 1.0]) @ _rotation(2, 12.0),
        "singular": np.diag([1.0, 0.0, 1.0, 1.0]),
        "near singular": near_singular,
        "just above singular": np.diag([1.0, 1.0, 2 * SINGULAR_RTOL, 1.0]),
        "zero": np.zeros((4, 4)),
        "projective": projective,
        "almost affine": almost_affine,
        "nan": nan,
        "inf": inf,
    }


@pytest.mark.parametrize("name, matrix", _matrices().items())
def test_affine_check_shortcut_agrees_with_affine_problem(name, matrix):
    assert _affine_problem(matrix) == affine_problem(matrix)


@pytest.mark.parametrize("name, matrix", _matrices().items())
def test_similarity_shortcut_agrees_with_similarity_scale(name, matrix):
    if not np.all(np.isfinite(matrix)):
        return  # a transform with NaN is refused before any scale is asked for
    assert sphere_scale(matrix[:3, :3]) == similarity_scale(matrix[:3, :3])


TRANSFORMED_SCENE = '''
class "Moved"
{
    double3 xformOp:translate = (0, 1, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
def Xform "Asset" (instanceable = true)
{
    def Sphere "Ball"
    {
        double3 xformOp:scale = (2, 2, 2)
        uniform token[] xformOpOrder = ["xformOp:scale"]
    }
}
def Xform "World"
{
    double3 xformOp:rotateXYZ = (10, 20, 30)
    double3 xformOp:translate = (1, 2, 3)
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]
    def Xform "Group"
    {
        double3 xformOp:scale = (1, 2, 1)
        uniform token[] xformOpOrder = ["xformOp:scale"]
        def Sphere "Squashed" { }
        def Sphere "Inherited" (inherits = </Moved>) { }
        def Sphere "Reset"
        {
            double3 xformOp:translate = (5, 0, 0)
            uniform token[] xformOpOrder = ["!resetXformStack!", "xformOp:translate"]
        }
        def Sphere "Inverted"
        {
            double3 xformOp:translate = (0, 0, 4)
            uniform token[] xformOpOrder = ["!invert!xformOp:translate"]
        }
        def Sphere "Hidden"
        {
            token visibility = "invisible"
        }
    }
    def "CopyA" (instanceable = true
        prepend references = </Asset>)
    {
        double3 xformOp:translate = (0, 0, -3)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def "CopyB" (instanceable = true
        prepend references = </Asset>)
    {
        double3 xformOp:translate = (0, 0, 3)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
}
'''


def test_cached_world_matrix_is_usds_per_prim_transform(usda):
    stage = Usd.Stage.Open(str(usda(TRANSFORMED_SCENE)))
    collector = Collector()
    prims = [p for p in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()) if p.IsA(UsdGeom.Gprim)]
    assert {"/World/CopyA/Ball", "/World/CopyB/Ball", "/World/Group/Reset"} <= {str(p.GetPath()) for p in prims}
    for prim in prims:  # in traversal order, as the compiler asks: parents are cached first
        expected = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.EarliestTime())).T
        assert np.array_equal(world_matrix(prim, collector), expected), prim.GetPath()
    assert not collector.errors


def test_compiled_transformed_scene_matches_per_prim_transforms(usda):
    path = usda(TRANSFORMED_SCENE)
    scene = compile_file(path)
    stage = Usd.Stage.Open(str(path))
    hidden = "/World/Group/Hidden"
    assert hidden not in scene.prim_paths and "/Asset/Ball" in scene.prim_paths
    for table in (scene.spheres, scene.ellipsoids):
        for row, prim_index in enumerate(table.prim):
            prim = stage.GetPrimAtPath(scene.prim_paths[prim_index])
            matrix = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.EarliestTime())).T
            if table is scene.spheres:
                assert np.array_equal(table.center[row], matrix[:3, 3])
            else:
                assert np.array_equal(table.object_to_world[row], matrix)  # radius 1: the transform itself


def test_a_failing_op_is_reported_for_every_prim_below_it(usda, capsys):
    from whitted.compiler import CompileError

    path = usda('''
def Xform "Bad" {
    string xformOp:translate = "x"
    uniform token[] xformOpOrder = ["xformOp:translate"]
    def Sphere "A" { }
    def Sphere "B" { }
}
def Sphere "Fine" { }
''')
    with pytest.raises(CompileError) as raised:
        compile_file(path)
    capsys.readouterr()  # USD's own printout of the error
    errors = [str(e) for e in raised.value.diagnostics]
    assert len([e for e in errors if "/Bad.xformOp:translate" in e and "an xform op needs" in e]) == 2, errors
    assert not any("/Fine" in e for e in errors)


def test_sphere_series_compiles_to_its_layout(tmp_path):
    from sphere_scenes import PALETTE, sphere_layout, write_usd
    layout = sphere_layout(40)
    scene = compile_file(write_usd(layout, tmp_path / "spheres.usda", width=32, height=24))
    assert scene.ellipsoids is None
    assert np.array_equal(scene.spheres.center, layout.centres)
    assert np.array_equal(scene.spheres.radius, layout.radii)
    looks = [int(scene.materials.names[m].rsplit("Look", 1)[1]) for m in scene.spheres.material]
    assert looks == layout.looks.tolist()
    np.testing.assert_allclose(scene.materials.diffuse_color[scene.spheres.material], np.array(PALETTE)[layout.looks], rtol=1e-6)
