"""Session 28: a recipe's ES stage and its selection rerun, by the recipe runner's own code
(`slung_train.recipe.Runner.run_es` / `select_es`), from the recipe's PPO pick as an earlier run
of the same recipe exported it, on the exact evaluator (slung.ExactMlp).

    python experiments/results/exact-mlp/es_stage.py race1 PICK.onnx PPO_LOG.json OUT EXPORT

The PPO stages are not rerun (they are bit for bit across machines: ../race1-recipe4/README.md):
OUT/recipe_log.json starts as PPO_LOG.json (that run's stage records and selection), the pick
goes to OUT/select/<stage>_<iteration>.onnx, and the runner then runs `[es]` into OUT/es and
the selection after it, writes OUT/recipe.log (the whole recipe's table: the earlier run's PPO
stages, this ES stage) and copies the chosen policy to EXPORT."""

import json
import shutil
import sys
from pathlib import Path

from slung_train.recipe import Runner, format_log
from slung_train.recipe_file import load


def main() -> None:
    name, pick, ppo_log, out, export = sys.argv[1:6]
    recipe = load(name)
    out_dir, export_path = Path(out), Path(export)
    (out_dir / "select").mkdir(parents=True, exist_ok=True)
    log = json.loads(Path(ppo_log).read_text())
    stage, it = log["select"]["chosen"]["stage"], log["select"]["chosen"]["iteration"]
    if not (out_dir / "recipe_log.json").exists():
        log["recipe"] = str(recipe.path)
        log.pop("es", None)
        (out_dir / "recipe_log.json").write_text(json.dumps(log, indent=2) + "\n")
    target = out_dir / "select" / f"{stage}_{it}.onnx"
    if not target.exists():
        shutil.copyfile(pick, target)
    runner = Runner(recipe, out_dir)
    runner.run_es(target)
    chosen = runner.select_es(stage, it)
    export_path.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(chosen, export_path)
    runner.log["policy"] = str(export_path)
    runner.write_log()
    print(format_log(runner.log), end="")


if __name__ == "__main__":
    main()
