"""whitted.handout: what a student receives for an assignment, and nothing derived from its goldens.

* :mod:`.scene_json`: a compiled scene (:class:`whitted.core.ir.SceneIR`) as
  plain JSON (format ``whitted-scene``, version 1), every value resolved,
  with its image textures as PFM, PPM and PNG files; the format is
  in ``docs/scene-format.md`` ("The JSON scene of a handout") and its JSON
  Schema in ``schemas/scene.schema.json``;
* :mod:`.folder`: the handout folder (``whitted handout``): the assignment's
  USD files as given, each case's scene as JSON, the files to hand in
  (``handin.json`` and a README), the schemas and the student kit;
* :mod:`.selfcheck`: a submission checked against a handout's ``handin.json``
  with the grader's own reading and messages (``whitted selfcheck``).

Above the stages, like :mod:`whitted.batch`: no stage imports it.
"""
