"""experiments/benchmarks/mutation.py: how it names mutants' functions, reads diffs and matches equivalents."""

from mpadapt.experiments.benchmarks import mutation


def test_function_of_names_functions_and_methods():
    """mutmut 3 names a function's mutants x_NAME__mutmut_N and a method's xǁClassǁNAME__mutmut_N."""
    assert mutation.function_of("mpadapt.reps.x_dual__mutmut_12") == "dual"
    assert mutation.function_of("mpadapt.kinematics.x__check_q__mutmut_6") == "_check_q"
    assert mutation.function_of("mpadapt.gaussian.xǁGaussianǁkl__mutmut_3") == "Gaussian.kl"
    assert mutation.function_of("mpadapt.gaussian.xǁGaussianǁ__init____mutmut_1") == "Gaussian.__init__"


def test_diff_lines_keep_the_changed_code_whitespace_normalised():
    diff = "\n".join(["# mpadapt.kinematics.x__check_q__mutmut_6: survived", "--- mpadapt/kinematics.py",
                      "+++ mpadapt/kinematics.py", "@@ -1,5 +1,5 @@", " def _check_q(q, dtype):",
                      "-    if q.ndim < 1 or  q.shape[-1] != 7:", "+    if q.ndim < 1 and q.shape[-1] != 7:",
                      "         raise ValueError('x')"])
    assert mutation.diff_lines(diff) == (["if q.ndim < 1 or q.shape[-1] != 7:"],
                                         ["if q.ndim < 1 and q.shape[-1] != 7:"])


def test_every_equivalent_names_a_configured_module_and_a_reason():
    """Each judged-equivalent mutant belongs to a module of [tool.mpadapt.mutation.modules], names its function,
    changes at least one line and says why nothing observable changes."""
    known = mutation.modules()
    assert {"gaussian", "primitives", "reps", "adapter", "combination", "cmaes", "kinematics", "store",
            "experiment"} <= set(known)
    for e in mutation.equivalents():
        assert e.module in known and e.function and (e.before or e.after) and len(e.reason) > 20, e


def test_result_score_counts_timeouts_as_killed_and_leaves_out_equivalents():
    res = mutation.Result("m", statuses={"a": "killed", "b": "timeout", "c": "survived", "d": "survived",
                                         "e": "no tests"}, equivalent={"d": "same result"})
    assert res.killed == 2 and set(res.survivors) == {"c", "e"}
    assert res.row().split()[1:] == ["5", "2", "2", "1", "1", "50.0", "%"]
