"""Parameter profiles: ``params/<name>.yaml``, read and checked in one place.

A profile file has these top-level sections, and no others:

- ``dataset``: the world every notebook of the profile uses, ``data/<name>/``: its ``name`` and
  the fields of :class:`sfaloc.world.dataset.DatasetSpec` that differ from the spec's defaults.
  This is the one place a dataset's parameters are declared: notebook 01 and
  ``python -m sfaloc.world.dataset`` take the profile (and a dataset name), never the values.
- ``datasets`` (optional): more worlds by name, each a mapping of spec fields (notebook 08's
  seeded gardens).
- ``analysis`` (optional): how comparisons are worded, declared before the run
  (:class:`sfaloc.localization.analysis.Protocol`): ``equivalence_margin_m``.
- ``model`` (optional): the Fourier model's sizes, declared once for every notebook that has
  them as parameters (:data:`MODEL_KEYS`); a notebook's own section may set one again for that
  notebook only (a smaller world's smaller model), and should say why.
- one section per notebook, named after its file stem (``06-incremental``): values for the
  names its ``parameters`` cell declares (:mod:`sfaloc.artefact.runbook` checks each name).

Which profiles exist and whether a name is one: :func:`sfaloc.paths.profiles`,
:func:`sfaloc.paths.check_profile`.
"""

from __future__ import annotations

import copy
import functools
import re

import yaml

from sfaloc import paths

#: The keys of the optional ``analysis:`` section.
ANALYSIS_KEYS = ("equivalence_margin_m",)
#: The keys of the optional ``model:`` section (positive integers): the Fourier model's sizes.
MODEL_KEYS = ("linear_dim", "output_dim", "n_rows")
_NOTEBOOK_SECTION = re.compile(r"^\d\d-[a-z0-9-]+$")


def _fail(profile: str, what: str) -> ValueError:
    return ValueError(f"{paths.shown(paths.PARAMS / f'{profile}.yaml')}: {what}")


def load_profile(profile: str) -> dict:
    """The parsed and checked ``params/<profile>.yaml`` (a dict of sections).

    Raises ValueError, naming the file and what is wrong, for an unknown profile, a file that is
    not valid YAML, a section that is not a mapping, an unknown section, or a ``dataset``
    section without a valid ``name``."""
    paths.check_profile(profile)
    path = paths.PARAMS / f"{profile}.yaml"
    try:
        data = copy.deepcopy(_parse(path.read_text()))  # a copy: a caller may change what it is given
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise _fail(profile, f"not valid YAML{where}: {problem}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise _fail(profile, f"cannot be read ({err.__class__.__name__}: {err})") from None
    except ValueError as err:  # YAML's timestamp constructor on an impossible date (2019-02-30)
        raise _fail(profile, f"holds a value YAML reads as a date or time that does not exist ({err}); "
                             "write dates as YYYY-MM-DD with a real day") from None
    if not isinstance(data, dict):
        raise _fail(profile, "expected a mapping of sections (dataset, datasets, <notebook stem>), "
                             f"got {type(data).__name__}")
    for key, value in data.items():
        if not isinstance(value, dict):
            raise _fail(profile, f"section {key!r} must be a mapping of names to values, got {value!r}")
        if key in ("dataset", "datasets"):
            continue
        if key == "model":
            unknown = sorted(set(value) - set(MODEL_KEYS))
            if unknown:
                raise _fail(profile, f"model: unknown key(s) {', '.join(map(repr, unknown))}; it takes {', '.join(MODEL_KEYS)}")
            bad = {k: v for k, v in value.items() if isinstance(v, bool) or not isinstance(v, int) or v < 1}
            if bad:
                raise _fail(profile, f"model: {', '.join(f'{k}: {v!r}' for k, v in bad.items())}: sizes must be "
                                     "positive integers")
            continue
        if key == "analysis":
            unknown = sorted(set(value) - set(ANALYSIS_KEYS))
            if unknown:
                raise _fail(profile, f"analysis: unknown key(s) {', '.join(map(repr, unknown))}; "
                                     f"it takes {', '.join(ANALYSIS_KEYS)}")
            margin = value.get("equivalence_margin_m", 0.1)
            if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not 0 < margin < 100:
                raise _fail(profile, f"analysis: equivalence_margin_m must be a number of metres > 0 (e.g. 0.1), "
                                     f"got {margin!r}")
            continue
        if key == "common":
            raise _fail(profile, "the section 'common' is gone: the dataset's name is now `name:` in the "
                                 "`dataset:` section, and `profile` is the file's name")
        if not _NOTEBOOK_SECTION.match(str(key)) or not (paths.NOTEBOOKS / f"{key}.ipynb").is_file():
            raise _fail(profile, f"section {key!r} names no notebook (there is no notebooks/{key}.ipynb); "
                                 "sections: dataset, datasets, analysis, model, and one per notebook stem such as "
                                 "06-incremental")
    if "dataset" not in data:
        raise _fail(profile, "has no `dataset:` section (its `name:` is the folder under data/)")
    names = [_dataset_name(profile, data["dataset"].get("name"), "dataset: name")]
    for name, fields in data.get("datasets", {}).items():
        names.append(_dataset_name(profile, name, "a name under datasets:"))
        if not isinstance(fields, dict):
            raise _fail(profile, f"datasets: {name} must be a mapping of spec fields, got {fields!r}")
        if "name" in fields:
            raise _fail(profile, f"datasets: {name} sets name; the key above it is the dataset's name")
    if len(set(names)) != len(names):
        raise _fail(profile, f"a dataset name is used twice: {', '.join(names)}")
    return data


@functools.lru_cache(maxsize=16)
def _parse(text: str):
    """``text`` parsed as YAML, once per process for each text: a process reads its profile many
    times (the runbook, a notebook's every step), and PyYAML takes ~10 ms for one here."""
    return yaml.safe_load(text)


def _dataset_name(profile: str, name, where: str) -> str:
    try:
        return paths.check_dataset_name(name)
    except ValueError as err:
        raise _fail(profile, f"{where}: {err}") from None


def dataset_names(profile: str) -> list[str]:
    """The profile's datasets: its main one (``dataset: name``) first, then ``datasets:`` in order."""
    data = load_profile(profile)
    return [data["dataset"]["name"], *data.get("datasets", {})]


def dataset_fields(profile: str, name: str | None = None) -> tuple[str, dict]:
    """(name, spec fields) of one of the profile's datasets (default: its main one).

    The fields are the profile's values only; :class:`sfaloc.world.dataset.DatasetSpec` fills in
    its defaults and checks them. Raises ValueError for a name the profile does not declare."""
    data = load_profile(profile)
    main = dict(data["dataset"])
    main_name = main.pop("name")
    if name is None or name == main_name:
        return main_name, main
    if name in data.get("datasets", {}):
        return name, dict(data["datasets"][name])
    raise _fail(profile, f"declares no dataset {name!r}; its datasets: {', '.join(dataset_names(profile))}")


def notebook_section(profile: str, notebook: str) -> dict:
    """The values ``params/<profile>.yaml`` gives the notebook with stem ``notebook``."""
    return dict(load_profile(profile).get(notebook, {}))


def analysis_section(profile: str) -> dict:
    """The values of ``params/<profile>.yaml``'s ``analysis:`` section (empty when it has none)."""
    return dict(load_profile(profile).get("analysis", {}))


def model_section(profile: str) -> dict:
    """The values of ``params/<profile>.yaml``'s ``model:`` section (empty when it has none)."""
    return dict(load_profile(profile).get("model", {}))
