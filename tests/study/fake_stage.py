"""Stand-in for the stage commands in pipeline-runner tests: ``python fake_stage.py STAGE ...``.

Records its arguments in ``$FAKE_STAGE_LOG`` and writes what the real stage would leave for
the next one; ``FAKE_STAGE_FAIL=STAGE`` makes that stage exit 2 with a message,
``FAKE_STAGE_STATUS`` is the status the fake sphrun leaves in run.json (default finished) and
``FAKE_STAGE_SLEEP=sphrun`` makes it hang after its first line (for stage timeouts).
"""

import json
import os
import sys
from pathlib import Path

stage, args = sys.argv[1], sys.argv[2:]
with open(os.environ["FAKE_STAGE_LOG"], "a") as fh:
    fh.write(json.dumps([stage, *args]) + "\n")
if os.environ.get("FAKE_STAGE_FAIL") == stage:
    print(f"{stage}: error: something named went wrong", file=sys.stderr)
    sys.exit(2)
if stage == "render":
    out = Path(args[args.index("-o") + 1])
    out.mkdir(parents=True, exist_ok=True)
    (out / "Chute_Def.xml").write_text("<case/>\n")
    (out / "Chute_Spillway.json").write_text('{"edges": [[0, 1], [1, 0]]}\n')
    print(out / "Chute_Def.xml")
elif stage == "gencase":
    Path(args[1]).mkdir(parents=True, exist_ok=True)
elif stage == "sphrun":  # run.json as sphrun leaves it; FAKE_STAGE_STATUS for another ending
    status = os.environ.get("FAKE_STAGE_STATUS", "finished")
    Path(args[0], "run.json").write_text(json.dumps({"status": status, "message": ""}) + "\n")
    print("sphrun: a line the log shows as it comes", flush=True)
    if os.environ.get("FAKE_STAGE_SLEEP") == stage:
        import time

        time.sleep(60)
elif stage == "measuretool":
    prefix = Path(args[args.index("-savecsv") + 1])
    prefix.parent.mkdir(parents=True, exist_ok=True)
    rows = ["t_start [s];t_end [s];quantity;mean;std;n"]
    for name, mean in (("eta", 61.5), ("E1", 1.2), ("E2", 0.462), ("h2", 0.05), ("v2", 3.1),
                       ("Y90_0", 0.03)):
        rows.append(f"1.0;2.0;{name};{mean};0.1;10")
    Path(f"{prefix}_SpillwaySummary.csv").write_text("\n".join(rows) + "\n")
