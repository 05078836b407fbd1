"""whitted's procedural shaders, registered with USD's shader registry (Sdr).

The definitions live in one file, ``schemas/resources/shaderDefs.usda``, in
USD's shader-definition format (the one usdShaders uses for UsdUVTexture),
and whitted's plugin names it in its ``plugInfo.json`` (``Info`` key
``ShaderDefinitions``, paths relative to the plugin's resources). Once
``whitted.compiler`` is imported, USD's code in the same process (its
validators, for one) finds ``whitted:checker`` and the others with
``Sdr.Registry().GetShaderNodeByIdentifier``, and the compiler reads the
input names, types, defaults and allowed tokens from the same nodes.

Why the compiler registers them itself: Sdr only discovers shader nodes
through discovery plugins, which are C++ types (a resource-only plugin cannot
declare one, and ``Sdr.DiscoveryPlugin`` cannot be instantiated from Python,
nor a Python class passed to ``SetExtraDiscoveryPlugins``); usdShaders'
discovery plugin reads only its own ``shaderDefs.usda``, and the filesystem
discovery plugin takes a node's identifier from its file name. So each
definition is added with ``Sdr.Registry().AddDiscoveryResult``, the registry's
public hook for nodes its plugins do not find, under its ``info:id`` (a prim
name cannot hold the colon of ``whitted:checker``; the prim name goes in the
discovery result's sub-identifier, where USD's definition parser looks next).
"""

from __future__ import annotations

from dataclasses import dataclass

from pxr import Plug, Sdf, Sdr, Tf, Usd, UsdShade

from .values import check_value

PLUGIN_NAME = "whitted"
INFO_KEY = "ShaderDefinitions"
PARAM_METADATA = "whittedParam"

# Sdf value types of the definitions' inputs -> the value kinds of values.read().
_VALUE_KINDS = {"float": "float", "int": "int", "token": "token", "color3f": "color3", "float2": "float2", "float4": "float4"}


@dataclass(frozen=True)
class InputDefinition:
    """One input of a shader definition, as Sdr holds it.

    ``kind`` is the value kind of :func:`whitted.compiler.values.read`
    (``float``, ``int``, ``token``, ``color3``, ``float2``, ``float4``);
    ``default`` a float, int, str or tuple of floats; ``allowed`` the allowed
    tokens (empty: any value); ``param`` the first index of the input in the
    IR's ``textures.params`` row (a token stores the index of its value in
    ``allowed``), or ``None`` for inputs with IR fields of their own.
    """

    name: str
    kind: str
    default: object
    allowed: tuple[str, ...] = ()
    param: int | None = None


@dataclass(frozen=True)
class ShaderDefinition:
    """A shader node registered with Sdr: its ``info:id``, inputs and output names."""

    identifier: str
    inputs: tuple[InputDefinition, ...]
    outputs: tuple[str, ...]

    def input(self, name: str) -> InputDefinition:
        """The input called ``name`` (without ``inputs:``); ``KeyError`` if the shader has none."""
        for definition in self.inputs:
            if definition.name == name:
                return definition
        raise KeyError(f"{self.identifier} has no input {name!r}")


def definition_files() -> list[str]:
    """The shader-definition layers whitted's plugin lists, as absolute paths.

    Raises ``RuntimeError`` when the plugin is not registered or a file is
    missing: a broken installation, not a bad scene.
    """
    plugin = Plug.Registry().GetPluginWithName(PLUGIN_NAME)
    if plugin is None:
        raise RuntimeError(f"USD plugin {PLUGIN_NAME!r} is not registered (import whitted.compiler first)")
    paths = []
    for name in plugin.metadata.get(INFO_KEY, []):
        path = plugin.FindPluginResource(name, verify=True)
        if not path:
            raise RuntimeError(f"plugin {PLUGIN_NAME!r} lists shader definitions {name!r}, which are not in {plugin.resourcePath}")
        paths.append(path)
    return paths


_registered: dict[str, ShaderDefinition] | None = None


def register_shader_definitions() -> dict[str, ShaderDefinition]:
    """Add every definition of whitted's plugin to Sdr (once) and return them by ``info:id``."""
    global _registered
    if _registered is None:
        _registered = _register()
    return dict(_registered)


def _register() -> dict[str, ShaderDefinition]:
    try:
        registry = Sdr.Registry()
    except Tf.ErrorException as exc:  # usd-core 25.5's package cannot load Sdr's plugins
        version = ".".join(map(str, Usd.GetVersion()[1:]))  # (0, 25, 5) -> 25.5
        raise RuntimeError(f"USD {version} cannot build its shader registry (Sdr); whitted needs usd-core 26.5 or newer") from exc
    identifiers = []
    for path in definition_files():
        stage = Usd.Stage.Open(Sdf.Layer.FindOrOpen(path))
        for prim in stage.GetPseudoRoot().GetChildren():
            shader = UsdShade.Shader(prim)
            identifier = shader.GetIdAttr().Get() if shader else None  # info:id, whatever the implementation source
            results = UsdShade.ShaderDefUtils.GetDiscoveryResults(shader, path) if identifier else []
            if not results:
                raise RuntimeError(f"{path}: <{prim.GetPath()}> is not a shader definition with an info:id and a source asset")
            for result in results:
                registry.AddDiscoveryResult(_under_identifier(result, identifier, prim.GetName()))
            identifiers.append(identifier)
    return {identifier: _definition(identifier, node) for identifier, node in _parse(registry, identifiers).items()}


def _under_identifier(result, identifier: str, prim_name: str):
    """A copy of a discovery result (read-only in Python) with ``identifier`` and the prim's name as sub-identifier."""
    # USD 26 calls the family and the source type "function" and "shading system"; 25 knows only the old names.
    function = result.function if hasattr(result, "function") else result.family
    shading_system = result.shadingSystem if hasattr(result, "shadingSystem") else result.sourceType
    return Sdr.NodeDiscoveryResult(
        identifier, result.version, result.name, function, result.discoveryType, shading_system,
        result.uri, result.resolvedUri, result.sourceCode, result.metadata, result.blindData, prim_name,
    )


def _parse(registry, identifiers: list[str]) -> dict:
    """Have Sdr parse the nodes now, dropping USD's one remark on the way.

    The parser first tries the identifier itself as a prim name and warns that
    ``whitted:checker`` is none; Tf.DiagnosticTrap (USD 26.5 and newer) keeps
    that from every user. Older USD prints it, once per shader.
    """
    if not hasattr(Tf, "DiagnosticTrap"):
        return {identifier: registry.GetShaderNodeByIdentifier(identifier) for identifier in identifiers}
    expected = {f"Invalid prim name '{identifier}'" for identifier in identifiers}
    with Tf.DiagnosticTrap() as trap:
        nodes = {identifier: registry.GetShaderNodeByIdentifier(identifier) for identifier in identifiers}
        trap.EraseMatching(lambda diagnostic: diagnostic.commentary in expected)
    return nodes


def _definition(identifier: str, node) -> ShaderDefinition:
    if node is None or not node.IsValid():
        raise RuntimeError(f"Sdr cannot parse whitted's shader definition {identifier!r}")
    inputs = []
    for name in node.GetShaderInputNames():
        prop = node.GetShaderInput(name)
        sdf_type = str(prop.GetTypeAsSdfType().GetSdfType())
        if sdf_type not in _VALUE_KINDS:
            raise RuntimeError(f"{identifier}: input {name!r} has type {sdf_type}, which whitted does not read")
        kind = _VALUE_KINDS[sdf_type]
        ok, default = check_value(prop.GetDefaultValueAsSdfType(), kind)
        if not ok:
            raise RuntimeError(f"{identifier}: input {name!r} has no valid default")
        param = prop.GetMetadata().get(PARAM_METADATA)
        allowed = tuple(option for option, _ in prop.GetOptions())
        inputs.append(InputDefinition(str(name), kind, default, allowed, None if param is None else int(param)))
    return ShaderDefinition(identifier, tuple(inputs), tuple(str(n) for n in node.GetShaderOutputNames()))


__all__ = ["InputDefinition", "ShaderDefinition", "definition_files", "register_shader_definitions"]
