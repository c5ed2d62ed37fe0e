"""codegen: the generated C++ controller, compiled and stepped against a NumPy simulation."""
import re
import shutil
import subprocess

import numpy as np
import pytest

import kestrel


def controller():
    rng = np.random.default_rng(4)
    A = rng.standard_normal((3, 3))
    A *= 0.9 / np.max(np.abs(np.linalg.eigvals(A)))
    return kestrel.StateSpace(A, rng.standard_normal((3, 2)), rng.standard_normal((1, 3)),
                              rng.standard_normal((1, 2)), 0.001)


def test_generated_module_runs_like_the_state_space_model(tmp_path):
    compiler = shutil.which("c++") or shutil.which("g++")
    if compiler is None:
        pytest.skip("no C++ compiler")
    K = controller()
    module = kestrel.codegen(K, name="ctl")
    assert module.header_name == "ctl.hpp" and module.multiply_adds == 3 * 5 + 1 * 5
    module.write(str(tmp_path))
    steps = 20
    u = np.random.default_rng(9).standard_normal((steps, 2))
    main = tmp_path / "main.cpp"
    main.write_text(
        '#include <cstdio>\n#include "ctl.hpp"\nint main() {\n'
        "  using namespace kestrel_generated;\n  ctl_state s;\n"
        "  ctl_init(ctl_default_params, s);\n"
        f"  const double u[{steps}][2] = {{{','.join('{%r,%r}' % tuple(r) for r in u)}}};\n"
        f"  for (int k = 0; k < {steps}; ++k) {{\n    double y[1];\n"
        "    ctl_step(ctl_default_params, s, u[k], y);\n"
        '    std::printf("%.17g\\n", y[0]);\n  }\n}\n')
    exe = tmp_path / "run"
    subprocess.run([compiler, "-std=c++17", "-ffp-contract=off", "-O1", "-o", str(exe),
                    str(main), str(tmp_path / "ctl.cpp")], check=True, cwd=tmp_path)
    y = np.array([float(line) for line in subprocess.run(
        [str(exe)], check=True, capture_output=True, text=True).stdout.split()])
    x = np.zeros(3)
    expected = []
    for k in range(steps):
        expected.append((K.C @ x + K.D @ u[k])[0])
        x = K.A @ x + K.B @ u[k]
    assert np.allclose(y, expected, rtol=1e-12, atol=1e-14)


def test_codegen_discretizes_with_ts_and_is_deterministic():
    Kc = kestrel.StateSpace([[-1.0]], [[1.0]], [[2.0]], [[0.5]])
    first, again = kestrel.codegen(Kc, Ts=0.01), kestrel.codegen(Kc, Ts=0.01)
    assert first.header == again.header and first.data_hash == again.data_hash
    # The constants are the ZOH model's: Ad = e^{-Ts}, Bd = 1 - e^{-Ts}, C, D.
    block = first.source.split("controller_default_params = {", 1)[1].split(";", 1)[0]
    constants = [float(x) for x in re.findall(r"[-+0-9.eE]+", block)]
    assert np.allclose(constants, [np.exp(-0.01), 1 - np.exp(-0.01), 2.0, 0.5], rtol=1e-15)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(), "continuous|discrete"),
        (dict(Ts=0.01, name="class"), "name|keyword"),
        (dict(Ts=0.01, y_min=[-1.0]), "y_max: missing"),
        (dict(Ts=0.01, precision="half"), "precision|half"),
    ],
)
def test_codegen_bad_input_is_a_value_error(kwargs, message):
    Kc = kestrel.StateSpace([[-1.0]], [[1.0]], [[2.0]], [[0.5]])
    with pytest.raises(ValueError, match=message):
        kestrel.codegen(Kc, **kwargs)
