"""The build's side of the scheme protocol (sphcore.plugin_build): the module generated from a
scheme's declaration, and the check that stops a build on a missing or mistyped hook by name."""
import re

import pytest

from sphcore.config import ParamSpec
from sphcore.fields import FieldSpec
from sphcore.plugin_build import HOOKS, PluginBuildError, check_hooks, generate_module, scheme_folder
from sphcore.scheme import Scheme, registry

TOY = Scheme(name="probe", package="probe", loops=("density", "force"),
             fields=(FieldSpec("u_full"), FieldSpec("curl_v", components=3)),
             parameters=(ParamSpec("viscosity_alpha", float, 0.8, c_name="alpha"),
                         ParamSpec("limiter", bool, True),
                         ParamSpec("riemann_solver", str, "hllc", choices=("hllc", "exact"))))


def hooks_text(scheme, skip=(), replace=None):
    """A hooks file defining every hook the scheme needs with the protocol's signatures."""
    lines = ["ctypedef struct DensityAcc:\n    double x\n", "ctypedef struct ForceAcc:\n    double x\n"]
    if "gradient" in scheme.loops:
        lines.append("ctypedef struct GradientAcc:\n    double x\n")
    for hook in HOOKS:
        if hook.name in skip or (hook.loop is not None and hook.loop not in scheme.loops):
            continue
        sig = replace.get(hook.name, hook.signature()) if replace else hook.signature()
        params = ", ".join(f"{t} a{k}" for k, t in enumerate(hook.params))
        lines.append(sig.replace(f"({', '.join(hook.params)})", f"({params})") + ":\n    pass\n")
    return "\n".join(lines)


def test_generated_module_declares_fields_parameters_and_loops():
    """Each FieldSpec becomes a pointer and one fill line, each ParamSpec a member under its C name
    (a bool a bint, a string with choices an index with named constants), and the density loop of
    a scheme without a gradient loop ends in prepare_force."""
    text = generate_module(TOY, hooks_text(TOY))
    assert "    double* u_full    #" in text and "    double* curl_v    # (n, 3)" in text
    assert 's.curl_v = field_ptr(p, "curl_v", 3)' in text
    assert "    double alpha    # SPH:viscosity_alpha" in text
    assert 'sp.alpha = params["viscosity_alpha"]' in text
    assert 'sp.limiter = 1 if params["limiter"] else 0' in text
    assert "RIEMANN_SOLVER_HLLC = 0" in text and "RIEMANN_SOLVER_EXACT = 1" in text
    assert "sp.riemann_solver = ('hllc', 'exact').index(params[\"riemann_solver\"])" in text
    assert "cdef bint KEEP_DENSITY_LISTS = False" in text
    assert re.search(r"after_density\(Ctx\* x, int i\) noexcept nogil:\n    prepare_force\(x, i\)", text)
    assert "gradient_loop.pxi" not in text


def test_missing_hook_names_the_hook_and_the_scheme():
    with pytest.raises(PluginBuildError, match=r"scheme 'probe' .*hook kick_extra .* is missing: "
                                               r"define `cdef inline void kick_extra\(Ctx\*, int, double\)"):
        generate_module(TOY, hooks_text(TOY, skip=("kick_extra",)))


def test_wrong_signature_names_the_hook_and_both_signatures():
    bad = {"force_pair": "cdef inline void force_pair(Ctx*, int, int, double, double*, ForceAcc*) noexcept nogil"}
    with pytest.raises(PluginBuildError, match=r"hook force_pair is `cdef void force_pair\(Ctx\*, int, int, "
                                               r"double, double\*, ForceAcc\*\).*expected"):
        generate_module(TOY, hooks_text(TOY, replace=bad))


def test_gradient_hooks_follow_the_declared_loops():
    """A gradient hook is required exactly when the scheme runs a gradient loop, and so is its
    accumulator struct."""
    with_gradient = Scheme(name="g", package="g", loops=("density", "gradient", "force"),
                           fields=(), parameters=())
    text = generate_module(with_gradient, hooks_text(with_gradient))
    assert "cdef bint KEEP_DENSITY_LISTS = True" in text and "prepare_gradient(x, i)" in text
    with pytest.raises(PluginBuildError, match="hook reset_gradient"):
        check_hooks(with_gradient, hooks_text(with_gradient, skip=("reset_gradient",)), "hydro.pxi")
    with pytest.raises(PluginBuildError, match="defined but the scheme runs no gradient loop"):
        check_hooks(TOY, hooks_text(with_gradient), "hydro.pxi")
    with pytest.raises(PluginBuildError, match="accumulator struct GradientAcc is missing"):
        check_hooks(with_gradient, hooks_text(with_gradient).replace("GradientAcc:", "Other:"), "x")


def test_free_string_parameter_cannot_reach_c():
    free = Scheme(name="s", package="s", fields=(), parameters=(ParamSpec("label", str, "a"),))
    with pytest.raises(PluginBuildError, match="parameter 'label' is a free string"):
        generate_module(free, hooks_text(free))


@pytest.mark.parametrize("name", sorted(registry()))
def test_registered_schemes_build_from_their_folder(name):
    """Every registered scheme's folder holds its hooks, and they pass the check; the generated
    module beside them is what the build compiled."""
    scheme = registry()[name]
    folder = scheme_folder(scheme)
    text = generate_module(scheme, (folder / "hydro.pxi").read_text())
    assert (folder / "_loops.pyx").read_text() == text


def test_pair_exchange_scheme_declares_its_pending_momentum():
    """A pair-exchange scheme names the 3-component field holding the momentum its pairs gave a
    particle since its last kick (the total momentum needs it); an SPH scheme names none."""
    pending = FieldSpec("dp", components=3)
    Scheme(name="e", package="e", loops=("density", "exchange"), fields=(pending,), parameters=(),
           pending_momentum="dp")
    with pytest.raises(ValueError, match="scheme 'e': the pair-exchange loop needs pending_momentum"):
        Scheme(name="e", package="e", loops=("density", "exchange"), fields=(pending,), parameters=())
    with pytest.raises(ValueError, match="needs pending_momentum"):
        Scheme(name="e", package="e", loops=("density", "exchange"), fields=(FieldSpec("dp"),),
               parameters=(), pending_momentum="dp")
    with pytest.raises(ValueError, match="pending_momentum is for the pair-exchange loop only"):
        Scheme(name="s", package="s", fields=(pending,), parameters=(), pending_momentum="dp")
