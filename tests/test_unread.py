"""Attributes a scene authors and no reader reads are reported, with the nearest valid name."""

import pytest

from whitted.compiler import compile_file

from conftest import SCENES

BOUND_BALL = '''
def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])
{
    double radius = 1
    rel material:binding = </M>
}
'''

GOOD_SPHERE = 'def Sphere "Other"\n{\n    double radius = 1\n}\n'


def unread(scene) -> list[str]:
    return [w for w in scene.warnings if "unread attribute" in w]


def the_warning(scene, where: str) -> str:
    found = [w for w in unread(scene) if where in w]
    assert len(found) == 1, scene.warnings
    return found[0]


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.usda")), ids=lambda p: p.name)
def test_every_shipped_scene_reads_every_attribute_it_authors(path):
    assert unread(compile_file(path)) == []


def test_typo_in_a_whitted_attribute_names_file_prim_attribute_and_the_near_miss(usda):
    path = usda('def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n    float whitted:kdd = 0.5\n}\n' + BOUND_BALL)
    warning = the_warning(compile_file(path), "whitted:kdd")
    assert warning == f"{path}: /M.whitted:kdd: unread attribute; did you mean whitted:kd?"


def test_typo_in_a_sphere_attribute(usda):
    path = usda('def Sphere "Ball"\n{\n    double radiuss = 2\n}\n')
    scene = compile_file(path)
    assert the_warning(scene, "/Ball.radiuss") == f"{path}: /Ball.radiuss: unread attribute; did you mean radius?"
    assert scene.spheres.radius[0] == 1.0  # the schema's fallback: the typo had no effect, hence the warning


def test_whitted_attribute_on_any_prim_is_checked(usda):
    path = usda(
        'def Xform "Group"\n{\n    token whitted:operaton = "union"\n    token whitted:operation = "union"\n}\n'
        'def Material "Plain"\n{\n    float whitted:kd = 0.5\n}\n' + GOOD_SPHERE
    )
    scene = compile_file(path)
    assert the_warning(scene, "whitted:operaton").endswith("unread attribute; did you mean whitted:operation?")
    assert the_warning(scene, "/Group.whitted:operation").endswith("whitted:operation belongs on a CsgBoolean prim")
    assert 'belongs on a Material with apiSchemas = ["WhittedMaterialAPI"]' in the_warning(scene, "/Plain.whitted:kd")



def test_the_warning_names_the_layer_that_authored_the_attribute(usda):
    sublayer = usda('over "Ball"\n{\n    double radiuss = 2\n}\n', name="props.usda")
    path = usda('(\n    subLayers = [@./props.usda@]\n)\ndef Sphere "Ball"\n{\n}\n')
    assert the_warning(compile_file(path), "radiuss").startswith(f"{sublayer}: /Ball.radiuss:")


def test_an_xform_op_missing_from_the_op_order_is_reported(usda):
    path = usda(
        'def Sphere "Ball"\n{\n    double3 xformOp:translate = (0, 1, 0)\n    double3 xformOp:scale = (2, 2, 2)\n'
        '    uniform token[] xformOpOrder = ["xformOp:scale"]\n}\n'
    )
    scene = compile_file(path)
    assert the_warning(scene, "xformOp:translate").endswith("it is not in xformOpOrder, so USD does not apply it")
    assert len(unread(scene)) == 1


def test_schema_attributes_whitted_does_not_use_are_reported(usda):
    path = usda(
        'def Material "M"\n{\n    token outputs:surface.connect = </M/S.outputs:surface>\n'
        '    def Shader "S"\n    {\n        uniform token info:id = "UsdPreviewSurface"\n'
        '        float inputs:clearcoat = 1\n        float inputs:roughnes = 0.3\n        token outputs:surface\n    }\n}\n'
        + BOUND_BALL.replace("double radius = 1", "double radius = 1\n    uniform bool doubleSided = 1")
        + 'def SphereLight "Bulb"\n{\n    token visibility = "invisible"\n}\n'
    )
    scene = compile_file(path)
    assert the_warning(scene, "inputs:clearcoat").endswith("whitted ignores it on a UsdPreviewSurface shader")
    assert the_warning(scene, "inputs:roughnes").endswith("did you mean inputs:roughness?")
    assert the_warning(scene, "/Ball.doubleSided").endswith("whitted ignores it on a Sphere prim")
    assert the_warning(scene, "/Bulb.visibility").endswith("whitted ignores it on a SphereLight prim")


def test_display_color_counts_as_read_only_without_a_bound_material(usda):
    color = '    color3f[] primvars:displayColor = [(1, 0, 0)]\n'
    bare = usda('def Sphere "Ball"\n{\n' + color + '}\n', name="bare.usda")
    assert unread(compile_file(bare)) == []
    bound = usda('def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n}\n' + BOUND_BALL.replace("{\n", "{\n" + color, 1))
    assert the_warning(compile_file(bound), "primvars:displayColor").endswith("the bound material gives the colour")


def test_what_usd_evaluates_for_whitted_is_not_reported(usda):
    # Transforms, visibility, purpose, extents, the camera's lens (Gf.Camera), shader outputs and ids.
    path = usda(
        'def Camera "Cam"\n{\n    float2 clippingRange = (0.1, 100)\n    float fStop = 0\n    token projection = "perspective"\n'
        '    float focalLength = 50\n    double3 xformOp:translate = (0, 0, 8)\n    uniform token[] xformOpOrder = ["xformOp:translate"]\n}\n'
        'def Sphere "Ball"\n{\n    double radius = 1\n    float3[] extent = [(-1, -1, -1), (1, 1, 1)]\n'
        '    token visibility = "inherited"\n    uniform token purpose = "default"\n}\n'
        'def Sphere "Guide"\n{\n    uniform token purpose = "guide"\n    double radiuss = 1\n}\n'
    )
    assert unread(compile_file(path)) == []  # the guide is not traced, so its attributes are not whitted's


def test_a_class_is_checked_where_it_is_inherited(usda):
    path = usda('class "Template"\n{\n    double radiuss = 2\n}\ndef Sphere "Ball" (inherits = </Template>)\n{\n}\n')
    assert the_warning(compile_file(path), "radiuss").startswith(f"{path}: /Ball.radiuss:")


def test_no_suggestion_for_a_name_far_from_every_known_one(usda):
    path = usda('def Sphere "Ball"\n{\n    float whitted:sparkle = 1\n}\n')
    assert the_warning(compile_file(path), "whitted:sparkle").endswith("whitted reads no attribute of this name here")


def test_a_bound_preview_surface_material_is_checked_itself(usda):
    path = usda(
        'def Material "M"\n{\n    float inputs:roughness = 0.3\n    token outputs:surface.connect = </M/S.outputs:surface>\n'
        '    def Shader "S"\n    {\n        uniform token info:id = "UsdPreviewSurface"\n        token outputs:surface\n    }\n}\n'
        + BOUND_BALL
    )
    assert the_warning(compile_file(path), "/M.inputs:roughness").endswith("whitted reads no attribute of this name here")


def test_a_bound_material_without_the_api_points_to_the_api(usda):
    path = usda('def Material "M"\n{\n    float whitted:kd = 0.5\n}\n' + BOUND_BALL)
    scene = compile_file(path)
    assert any("/M: material is neither WhittedMaterialAPI nor UsdPreviewSurface" in w for w in scene.warnings)
    expected = f'{path}: /M.whitted:kd: unread attribute: whitted:kd belongs on a Material with apiSchemas = ["WhittedMaterialAPI"]'
    assert the_warning(scene, "/M.whitted:kd") == expected
