# The evaluator's resume policy (idvs.eval.evaluator.EvaluatorConfig; `idvs eval`).
# A rerun with the same --out retries every route that crashed (or was cut short by an interrupted run),
# except one whose last max_identical_crashes attempts all crashed with the same status: it stays
# crashed, its statuses kept in its record's crash_history. Start a fresh --out to run it again.
max_identical_crashes: 2   # ours
