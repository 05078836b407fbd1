"""Probe pixels for a case: what they judge, whether they are robust to sampling, and which to pick.

A probe is graded by the golden tree of its pixel's centre. A student who
samples the pixel elsewhere (another spp, another jitter) meets other points
of the same surfaces, which the grader allows for; but where an edge or a
shadow's boundary crosses the pixel, some of the pixel meets other surfaces,
and the grader can only excuse that where one of the student's samples
happens to fall on the golden side. A **robust** probe is a pixel all of whose
samples (a 4 x 4 stratified set, jittered) meet the same surfaces, with the
same shadow verdicts, as its centre.

:func:`case_probe_report` traces a case's probes with the golden's code and
settings, and gives their coverage (:mod:`whitted.grader.coverage`) and
robustness; :func:`suggest_probes` searches the image for robust pixels that
together judge every concept the case is about.
"""

from __future__ import annotations

from dataclasses import dataclass, field

ROBUSTNESS_SAMPLES = 16
"""Samples per pixel (a 4 x 4 stratified, jittered set) traced to decide whether a probe is robust."""


@dataclass
class ProbeReport:
    """A case's probes traced: per probe its coverage and, if it is not robust, why; the warnings of the case."""

    coverage: list  # whitted.grader.coverage.ProbeCoverage, one per probe
    fragile: dict = field(default_factory=dict)  # (x, y) -> a sentence
    warnings: list = field(default_factory=list)
    summary: str = ""


def golden_document(scene, pixels, precision: str = "float64") -> dict:
    """The golden snapshot of ``pixels`` of ``scene`` (an IR at the case's settings), validated as the grader reads it."""
    from whitted.core import trace_format
    from whitted.tracer import probe, snapshot

    return trace_format.loads(trace_format.dumps(snapshot.snapshot(scene, probe.probe_pixels(scene, pixels, precision))))


def _signature(ray: dict, path: str = "") -> frozenset:
    """The surfaces a sample tree meets: (path, prim) of every ray and (path, light, blocker) of every shadow ray."""
    found = set()
    stack = [(ray, ray["kind"])]
    while stack:
        node, where = stack.pop()
        hit = node["hit"]
        found.add((where, None if hit is None else hit["prim"]))
        if hit is not None:
            for shadow in hit["shadows"]:
                blocker = shadow["blocked_by"]["prim"] if shadow["blocked_by"] else None
                found.add((where, shadow["light"], blocker))
        stack.extend((child, f"{where}/{child['kind']}") for child in node["children"])
    return frozenset(found)


def fragile_probes(scene, pixels) -> dict:
    """``(x, y) -> sentence`` for each pixel whose samples do not all meet what its centre meets."""
    from whitted.tracer import probe, snapshot

    centre = snapshot.snapshot(scene.with_settings(samples_per_pixel=1), probe.probe_pixels(scene.with_settings(samples_per_pixel=1), pixels))
    spread = snapshot.snapshot(
        scene.with_settings(samples_per_pixel=ROBUSTNESS_SAMPLES),
        probe.probe_pixels(scene.with_settings(samples_per_pixel=ROBUSTNESS_SAMPLES), pixels),
    )
    out = {}
    for pixel, middle, samples in zip(pixels, centre["probes"], spread["probes"]):
        reference = _signature(middle["samples"][0])
        differing = sum(_signature(sample) != reference for sample in samples["samples"])
        if differing:
            out[tuple(pixel)] = (
                f"{differing} of {ROBUSTNESS_SAMPLES} samples of the pixel meet other surfaces or shadow verdicts than its "
                "centre (an edge or a shadow's boundary crosses it): a student who samples elsewhere may be judged on other rays"
            )
    return out


def case_probe_report(scene, pixels, features) -> ProbeReport:
    """Coverage and robustness of ``pixels`` for a case of ``features`` rendered as ``scene`` (an IR at its settings)."""
    from whitted.grader.coverage import coverage_warnings, describe, probe_coverage

    if not pixels:
        return ProbeReport([], {}, [], "no probes: the case is graded on its image alone")
    document = golden_document(scene, pixels)
    coverage = probe_coverage(document, tuple(features))
    fragile = fragile_probes(scene, pixels)
    warnings = coverage_warnings(document, coverage, tuple(features))
    warnings += [f"probe [{x}, {y}] is not robust: {why}" for (x, y), why in fragile.items()]
    return ProbeReport(coverage, fragile, warnings, describe(coverage, scene.settings.max_depth))


def suggest_probes(scene, features, count: int = 3, stride: int = 4, avoid=()) -> list[tuple[tuple[int, int], list[str]]]:
    """Up to ``count`` robust pixels (on a grid of ``stride``) that together judge every concept the case is about.

    Greedy: each pick is the robust pixel that adds the most concepts and facts not yet judged (the deepest
    generation counting as a fact of its own), ties broken by the number of checks. Returns ``((x, y),
    [what it adds])`` per pick.
    """
    from whitted.grader.coverage import probe_coverage

    s = scene.settings
    grid = [(x, y) for y in range(stride // 2, s.height, stride) for x in range(stride // 2, s.width, stride) if (x, y) not in set(avoid)]
    fragile = fragile_probes(scene, grid)
    robust = [pixel for pixel in grid if pixel not in fragile]
    coverage = probe_coverage(golden_document(scene, robust), tuple(features)) if robust else []
    candidates = []
    for pixel, cov in zip(robust, coverage):
        offers = {f"judges {c}" for c, n in cov.checks.items() if n}
        offers |= {f"shows {fact}" for fact, n in cov.facts.items() if n}
        if cov.deepest >= s.max_depth:
            offers.add(f"reaches depth {s.max_depth}")
        candidates.append((pixel, offers, sum(cov.checks.values())))
    picked, covered = [], set()
    for _ in range(count):
        best = max(candidates, key=lambda c: (len(c[1] - covered), c[2]), default=None)
        if best is None or not best[1] - covered:
            break
        picked.append((best[0], sorted(best[1] - covered)))
        covered |= best[1]
        candidates.remove(best)
    return picked
