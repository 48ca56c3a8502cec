"""`hetcov view`: a run in the browser, finished (play, pause, speed, scrub) or live (an in-process
run started with --view, a distributed run through its bus.json, or any run whose directory is
being written). The page is served from this package; nothing comes from the internet."""
