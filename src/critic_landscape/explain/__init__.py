"""``critic-landscape explain``: one run explained as a page a user reads in a browser.

One job per module: :mod:`.plan` (what applies to a run, refused by name before any work),
:mod:`.analyses` (the package's analyses of the plan, in processes, with progress),
:mod:`.measures` (the verdict table's numbers, read from the analyses' files), :mod:`.findings`
(what the within-configuration study found, read from its generated table), :mod:`.captions`
(one sentence per figure from the run's numbers), :mod:`.figures` (the package's figure makers),
:mod:`.page` (the HTML), :mod:`.build` (the page and summary.json from the files).
"""
