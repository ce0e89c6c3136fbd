"""The docstrings' examples run."""

import doctest

import gfi


def test_docstring_examples():
    finder = doctest.DocTestFinder()
    objects = [gfi, gfi.Learner, gfi.plants.RigidThrower, gfi.Batch]
    tests = [t for obj in objects for t in finder.find(obj, obj.__name__ if obj is gfi else None,
                                                     module=False, globs={"gfi": gfi})]
    examples = sum(len(t.examples) for t in tests)
    assert examples >= 20, [t.name for t in tests]
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, result
