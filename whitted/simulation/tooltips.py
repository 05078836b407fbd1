"""The tooltips (``<title>``) of the drawings: every number a snapshot holds for a ray, a hit or a shadow ray.

Names read from the snapshot go through :func:`~whitted.simulation.text.printable`,
so a prim path holding control characters shows them escaped and keeps the
SVG well-formed. Positions, directions and ``t`` are written with 6
significant digits, colours and factors with 4 decimals (the snapshot holds
the exact values).
"""

from __future__ import annotations

from .text import printable


def _num(x: float) -> str:
    return f"{x:.6g}"


def _vec(v) -> str:
    return "(" + ", ".join(_num(c) for c in v) + ")"


def _rgb(c) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in c) + ")"


def shadow_verdict(shadow: dict) -> str:
    """``lit``, ``partly lit`` or ``blocked by PRIM at t = ...``, with the transmittance S."""
    blocked = shadow["blocked_by"]
    s = shadow["transmittance"]
    if blocked is None:
        return f"lit (S = {s:.4g})"
    verb = "blocked" if s == 0 else "partly blocked"
    return f"{verb} by {printable(blocked['prim'])} at t = {_num(blocked['t'])} (S = {s:.4g})"


def shadow_title(shadow: dict, ray: dict) -> str:
    """The tooltip of a shadow ray from the hit of ``ray``."""
    origin = shadow.get("origin") or ray["hit"]["point"]
    length = "distant light (no length)" if shadow["length"] is None else f"length {_num(shadow['length'])}"
    return "\n".join((
        f"shadow ray to {printable(shadow['light'])} (from the hit of the {ray['kind']} ray of depth {ray['depth']})",
        f"origin {_vec(origin)}",
        f"direction {_vec(shadow['direction'])}",
        length,
        f"transmittance S = {shadow['transmittance']:.4f}",
        shadow_verdict(shadow),
    ))


def hit_lines(hit: dict) -> list[str]:
    """The lines that describe a hit: prim, t, point, normal, side, local colour, optics, shadows."""
    lines = [
        f"hit {printable(hit['prim'])} at t = {_num(hit['t'])} ({'entering' if hit['entering'] else 'exiting'})",
        f"point {_vec(hit['point'])}, normal {_vec(hit['normal'])}",
        f"local colour {_rgb(hit['local'])}",
    ]
    material = hit.get("material")
    if material:
        coefficients = ", ".join(f"{k} {material[k]:.4g}" for k in ("ka", "kd", "ks", "kr", "kt") if k in material)
        lines.append(f"material {printable(material.get('name', '?'))}: {coefficients}")
    if "fresnel" in hit or hit.get("total_internal_reflection"):
        lines.append(f"Fresnel F = {hit.get('fresnel', 0.0):.4f}" + ("; total internal reflection" if hit.get("total_internal_reflection") else ""))
    if "csg" in hit:
        lines.append(f"CSG solid {printable(hit['csg']['solid'])}, operand {printable(hit['csg']['operand'])}")
    lines.extend(f"shadow to {printable(s['light'])}: {shadow_verdict(s)}" for s in hit["shadows"])
    return lines


def ray_title(ray: dict) -> str:
    """The tooltip of a ray (its segment in the view, its node in the tree): every number of it and its hit."""
    lines = [
        f"{ray['kind']} ray, depth {ray['depth']}, weight {ray['weight']:.4f}",
        f"origin {_vec(ray['origin'])}",
        f"direction {_vec(ray['direction'])}",
    ]
    lines.extend(hit_lines(ray["hit"]) if ray["hit"] else ["escaped (returns the background)"])
    lines.append(f"returned colour {_rgb(ray['color'])}")
    return "\n".join(lines)


def hit_title(ray: dict) -> str:
    """The tooltip of a hit point: the ray that made it, then the hit."""
    return "\n".join([f"hit of the {ray['kind']} ray of depth {ray['depth']}", *hit_lines(ray["hit"]),
                      f"returned colour {_rgb(ray['color'])}"])
