"""Rules bundle and bundle_offpolicy (sweep mode): the fine rules' scripts of one run in turn, in
this interpreter, each given the input, output, params, wildcards and log its rule would give it
(critic_landscape.settings.bundle.Bundles.run_steps), so that the files are the fine rules'."""

import runpy
from pathlib import Path
from types import SimpleNamespace


class Named(list):
    """Snakemake's named list as a script reads it: the items in order (a list-valued entry
    flattened, if ``flatten``), each name an attribute, ``get`` and ``items``."""

    def __init__(self, entries: dict, flatten: bool = True) -> None:
        super().__init__()
        self._names = list(entries)
        for name, value in entries.items():
            self.extend(value if flatten and isinstance(value, list) else [value])
            setattr(self, name, value)

    def get(self, name, default=None):
        return getattr(self, name) if name in self._names else default

    def items(self):
        return [(name, getattr(self, name)) for name in self._names]


def main(sm) -> None:
    scripts = Path(sm.scriptdir)
    for step in sm.params.steps:
        job = SimpleNamespace(
            input=Named(step["input"]),
            output=Named(step["output"]),
            params=Named(step["params"], flatten=False),
            wildcards=Named(step["wildcards"]),
            log=[step["log"]],
            threads=sm.threads,
            resources=sm.resources,
            config=sm.config,
            rule=step["rule"],
            scriptdir=sm.scriptdir,
        )
        # each script starts with _common.start (threads, its own log) and ends by calling main
        runpy.run_path(str(scripts / step["script"]), {"snakemake": job}, run_name="__main__")


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
