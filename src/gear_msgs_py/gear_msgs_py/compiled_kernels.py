"""Numerical kernels compiled ahead of time, so that a process does not import numba.

The simulator's integrator and the diagnosis' kurtogram and VMD are numba functions. Numba
compiles them once per machine (``cache=True``), but every process that calls one still
imports numba and builds its compiler's type system before the first call: about 0.5-0.7 s
(`bench/bench_startup.py`), more than a one-second ``gear-sim synth`` or ``gear-diag analyze``
needs for its own work.

A :class:`KernelSet` names a package's kernels (the numba functions that Python code calls)
with their exact signatures. :meth:`KernelSet.build` compiles them into one CPython
extension module with numba's ahead-of-time compiler (``numba.pycc``), for this machine's CPU,
into a per-user cache directory. Afterwards an attribute of the set is the compiled function
of that module, loaded without numba; where no module is built (or ``GEAR_KERNELS=jit``),
it is the numba function itself, compiled (or loaded from numba's cache) on its first call,
as before. Both give the same numbers: the module is built from the same
numba functions, with their own options (``fastmath``, ``error_model``), and releases the GIL
like their ``nogil=True``; ``tests/gear_msgs_py/test_compiled_kernels.py`` checks it.

The module's name carries a key: a hash of the kernel sources, the Python ABI, numpy's major
version and the CPU's instruction set. An edited kernel, another interpreter or another CPU
finds no module and uses numba until the set is rebuilt (``gear-sim build-kernels``,
``gear-diag build-kernels``; ``make venv`` runs both).

``GEAR_KERNELS``: ``auto`` (default: the compiled module if built, else numba), ``jit``
(always numba), ``compiled`` (the compiled module or an error, for checks).
``GEAR_KERNEL_DIR`` overrides the directory (default ``$XDG_CACHE_HOME/gear-monitoring/
kernels``, else a per-user directory under the system temp dir).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.machinery
import importlib.util
import inspect
import logging
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gear_msgs_py.errors import GearError
from gear_msgs_py.numba_cache import cache_dir_candidates, can_write

__all__ = ['MODES', 'CompiledKernelError', 'Export', 'KernelSet', 'add_build_kernels_parser',
           'build_command', 'kernel_dir', 'load_kernel_set']

#: Accepted values of ``GEAR_KERNELS``.
MODES = ('auto', 'jit', 'compiled')
#: Bumped when the build itself changes (options, wrapper), so old modules are not reused.
_BUILD_FORMAT = 1

_log = logging.getLogger(__name__)


class CompiledKernelError(GearError, RuntimeError):
    """A compiled kernel module is required but missing, or cannot be built."""


@dataclass(frozen=True)
class Export:
    """One kernel of a set: where its numba function lives and its numba signature.

    Parameters
    ----------
    function : str
        ``'module:name'``, the module relative to the set's package
        (``'_vmd_kernels:admm_sweeps'``).
    signature : str
        Numba signature with return type, arrays C-contiguous (``'void(f8[::1], i8)'``).
    """

    function: str
    signature: str

    @property
    def module(self) -> str:
        """The module part of :attr:`function`."""
        return self.function.split(':')[0]

    @property
    def name(self) -> str:
        """The function part of :attr:`function`."""
        return self.function.split(':')[1]


def kernel_dir() -> Path:
    """Directory of the compiled modules: ``GEAR_KERNEL_DIR``, else the user's cache."""
    explicit = os.environ.get('GEAR_KERNEL_DIR')
    if explicit:
        return Path(explicit)
    home, fallback = cache_dir_candidates('kernels')
    return home if can_write(home) or home.is_dir() else fallback


def _module_file(module_name: str) -> Path:
    return kernel_dir() / (module_name + sysconfig.get_config_var('EXT_SUFFIX'))


def load_kernel_set(spec: str) -> KernelSet:
    """The set at ``spec``, ``'module:attribute'`` (``'gear_sim_node.model.kernels:KERNELS'``)."""
    module_name, _, attr = spec.partition(':')
    return getattr(importlib.import_module(module_name), attr)


def _cpu_signature() -> str:
    """The CPU's model and instruction-set flags (the module is built for this CPU)."""
    with contextlib.suppress(OSError):
        model = flags = ''
        with open('/proc/cpuinfo', encoding='utf-8', errors='replace') as f:
            for line in f:
                key, _, value = line.partition(':')
                key = key.strip()
                if key == 'model name' and not model:
                    model = value.strip()
                elif key in ('flags', 'Features') and not flags:
                    flags = ' '.join(sorted(value.split()))
                if model and flags:
                    break
        if model or flags:
            return f'{model}|{flags}'
    import platform

    return f'{platform.machine()}|{platform.processor()}'


def _mode() -> str:
    mode = os.environ.get('GEAR_KERNELS', 'auto').strip().lower() or 'auto'
    if mode not in MODES:
        msg = f'GEAR_KERNELS={mode!r}: expected one of {", ".join(MODES)}'
        raise CompiledKernelError(msg)
    return mode


class KernelSet:
    """The kernels of one package, compiled ahead of time where built, else by numba.

    Parameters
    ----------
    name : str
        Short name of the set (``'gear_sim'``), the stem of the module's file name.
    package : str
        The package holding the kernel modules (``'gear_sim_node.model'``).
    package_dir : path-like
        Its directory (``Path(__file__).parent`` of the module declaring the set).
    exports : mapping of str to Export
        Attribute name -> kernel.
    slp_vectorize : bool
        Compile with LLVM's SLP vectoriser (``NUMBA_SLP_VECTORIZE``, off by default in numba).
    depends : sequence of str
        Other modules of the package whose constants the kernels compile in (hashed too).
    """

    def __init__(self, name: str, package: str, package_dir: str | os.PathLike[str],
                 exports: Mapping[str, Export], *, slp_vectorize: bool = False,
                 depends: Sequence[str] = ()) -> None:
        self.name = name
        self.package = package
        self.package_dir = Path(package_dir)
        self.exports = dict(exports)
        self.slp_vectorize = slp_vectorize
        self.depends = tuple(depends)
        self._resolved: dict[str, Callable[..., Any]] = {}
        self._source: str | None = None  # 'compiled' or 'jit' once resolved

    # --- identity of a build -----------------------------------------------------------
    def sources(self) -> list[Path]:
        """The kernel modules' files (their text is part of the key)."""
        modules = {e.module for e in self.exports.values()} | set(self.depends)
        return [self.package_dir / f'{m}.py' for m in sorted(modules)]

    def key(self) -> str:
        """16 hex digits: sources, exports, build format, Python ABI, numpy major, CPU."""
        h = hashlib.sha256()
        for path in self.sources():
            h.update(path.name.encode())
            h.update(path.read_bytes())
        for attr, exp in sorted(self.exports.items()):
            h.update(f'{attr}={exp.function}:{exp.signature};'.encode())
        numpy_major = _numpy_major()
        h.update(f'{_BUILD_FORMAT}|{self.slp_vectorize}|{sysconfig.get_config_var("EXT_SUFFIX")}'
                 f'|numpy{numpy_major}|{_cpu_signature()}'.encode())
        return h.hexdigest()[:16]

    def module_name(self) -> str:
        """Name of the compiled module (it carries :meth:`key`)."""
        return f'_{self.name}_kernels_{self.key()}'

    def module_path(self) -> Path:
        """Where the compiled module is (or would be) for this machine."""
        return _module_file(self.module_name())

    def is_built(self) -> bool:
        """Whether the compiled module for this machine and these sources exists."""
        return self.module_path().is_file()

    # --- resolution ------------------------------------------------------------------------
    @property
    def source(self) -> str | None:
        """``'compiled'`` or ``'jit'``: where the kernels came from (None before first use)."""
        return self._source

    def __getattr__(self, attr: str) -> Callable[..., Any]:
        exports = self.__dict__.get('exports', {})
        if attr not in exports:
            raise AttributeError(attr)
        if self._source is None:
            self._resolve()
        if attr not in self._resolved:  # numba: each kernel on its first use only
            self._resolved[attr] = self.jit_function(attr)
        return self._resolved[attr]

    def _resolve(self) -> None:
        mode = _mode()
        module = None if mode == 'jit' else self._load_compiled(required=mode == 'compiled')
        if module is not None:
            self._resolved = {attr: getattr(module, attr) for attr in self.exports}
            self._source = 'compiled'
        else:
            self._source = 'jit'

    def _load_compiled(self, *, required: bool) -> Any:
        name = self.module_name()  # hashes the sources: once
        path = _module_file(name)
        if not path.is_file():
            if required:
                msg = (f'GEAR_KERNELS=compiled: no compiled {self.name} kernels at {path}; '
                       f'build them (gear-sim build-kernels / gear-diag build-kernels)')
                raise CompiledKernelError(msg)
            return None
        try:
            loader = importlib.machinery.ExtensionFileLoader(name, str(path))
            spec = importlib.util.spec_from_file_location(name, path, loader=loader)
            module = importlib.util.module_from_spec(spec)
            loader.exec_module(module)
        except ImportError as exc:
            if required:
                raise CompiledKernelError(f'{path}: {exc}') from exc
            _log.warning('compiled %s kernels at %s unusable (%s); using numba', self.name,
                         path, exc)
            return None
        return module

    def numba_function(self, attr: str) -> Any:
        """The numba function (dispatcher) behind kernel ``attr``."""
        exp = self.exports[attr]
        return getattr(importlib.import_module(f'{self.package}.{exp.module}'), exp.name)

    def jit_function(self, attr: str) -> Callable[..., Any]:
        """Kernel ``attr`` through numba (compiled, or loaded from numba's cache, when called).

        With ``slp_vectorize`` the call runs with numba's SLP setting on, which numba reads
        when it compiles (or loads) the function for new argument types.
        """
        dispatcher = self.numba_function(attr)
        if not self.slp_vectorize:
            return dispatcher

        def call(*args: Any) -> Any:
            with self._slp():
                return dispatcher(*args)

        call.__name__ = call.__qualname__ = attr
        return call

    @contextlib.contextmanager
    def _slp(self) -> Iterator[None]:
        if not self.slp_vectorize:
            yield
            return
        import numba.core.config

        old = numba.core.config.SLP_VECTORIZE
        numba.core.config.SLP_VECTORIZE = 1
        try:
            yield
        finally:
            numba.core.config.SLP_VECTORIZE = old

    # --- building ----------------------------------------------------------------------
    def build(self, spec: str, *, force: bool = False, quiet: bool = False) -> Path:
        """Compile the set into :meth:`module_path` (a child process; about 15-60 s).

        Parameters
        ----------
        spec : str
            ``'module:attribute'`` of this set, for the child to import it.
        force : bool
            Rebuild even when the module exists.
        quiet : bool
            Print nothing.
        """
        path = self.module_path()
        if path.is_file() and not force:
            if not quiet:
                print(f'[kernels] {self.name}: up to date ({path})', flush=True)
            return path
        if not quiet:
            print(f'[kernels] {self.name}: compiling {len(self.exports)} kernels for this CPU '
                  f'(once per machine, 15-60 s) ...', flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, '-m', 'gear_msgs_py.compiled_kernels', spec],
                              capture_output=True, text=True, check=False)
        if proc.returncode != 0 or not path.is_file():
            tail = '\n'.join((proc.stderr or proc.stdout).strip().splitlines()[-8:])
            msg = f'building the {self.name} kernels failed (exit {proc.returncode}):\n{tail}'
            raise CompiledKernelError(msg)
        if not quiet:
            print(f'[kernels] {self.name}: done in {time.perf_counter() - t0:.0f} s -> {path}',
                  flush=True)
        return path

    def _compile_here(self) -> Path:
        """Body of the child process: numba.pycc, the exports wrapped, atomic install."""
        from numba.core import compiler as numba_compiler
        from numba.pycc import CC
        from numba.pycc import compiler as pycc_compiler

        class _ReleaseGil(numba_compiler.Flags):
            # The exported wrappers release the GIL like the kernels' nogil=True: a diagnosis
            # thread does not hold up another while it runs a kernel.
            def __init__(self, *args: Any, **kwargs: Any) -> None:
                super().__init__(*args, **kwargs)
                self.release_gil = True

        pycc_compiler.Flags = _ReleaseGil
        name = self.module_name()
        target = _module_file(name)
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=target.parent, prefix='.build-') as tmp:
            cc = CC(name)
            cc.output_dir = tmp
            cc.target_cpu = 'host'
            cc.verbose = False
            with self._slp():
                for attr, exp in self.exports.items():
                    cc.export(attr, exp.signature)(
                        _call_through(attr, self.numba_function(attr), exp.signature))
                cc.compile()
            built = next(Path(tmp).glob(name + '*'))
            os.replace(built, target)
        return target


def add_build_kernels_parser(subparsers: Any, spec: str, *, prog: str) -> None:
    """Add the ``build-kernels`` subcommand of a CLI, for the set at ``spec``.

    ``spec`` is ``'module:attribute'``; the module is imported only when the command runs, so
    ``--help`` stays instant.
    """
    build = subparsers.add_parser(
        'build-kernels', help='compile the numerical kernels ahead of time for this machine '
                              '(once; later runs start without numba)')
    build.add_argument('--force', action='store_true', help='rebuild even if up to date')
    build.add_argument('--check', action='store_true',
                       help='only say whether they are built (exit 1 if not)')
    build.set_defaults(func=lambda args: build_command(spec, prog=prog, force=args.force,
                                                       check=args.check))


def build_command(spec: str, *, prog: str, force: bool = False, check: bool = False) -> int:
    """Body of the ``build-kernels`` subcommands: build (or ``check``) one set; exit code.

    0: built (or up to date); 1: ``check`` found it missing, or the build failed (the message
    says why; the kernels then run through numba, correct but 0.5-0.7 s slower to start).
    """
    kernel_set = load_kernel_set(spec)
    if check:
        built = kernel_set.is_built()
        print(f'{kernel_set.name} kernels: {"built" if built else "not built"} '
              f'({kernel_set.module_path()})')
        return 0 if built else 1
    try:
        kernel_set.build(spec, force=force)
    except CompiledKernelError as exc:
        print(f'{prog} build-kernels: error: {exc}', file=sys.stderr)
        return 1
    return 0


def _numpy_major() -> str:
    import numpy  # loaded already by whatever calls a kernel

    return numpy.__version__.split('.')[0]


def _call_through(attr: str, dispatcher: Any, signature: str) -> Callable[..., Any]:
    """A Python function of the kernel's leading parameters that calls the numba function.

    numba compiles the call with the numba function's own options into the module; the
    signature may leave out trailing parameters that have defaults.
    """
    from numba.core import sigutils

    args, _ = sigutils.normalize_signature(signature)
    params = list(inspect.signature(dispatcher.py_func).parameters)[:len(args)]
    text = f'def {attr}({", ".join(params)}):\n    return _kernel({", ".join(params)})\n'
    namespace: dict[str, Any] = {'_kernel': dispatcher}
    exec(compile(text, f'<compiled kernel {attr}>', 'exec'), namespace)  # noqa: S102
    return namespace[attr]


def _main(argv: list[str]) -> int:
    """``python -m gear_msgs_py.compiled_kernels MODULE:ATTR``: build that set (child)."""
    if len(argv) != 1 or ':' not in argv[0]:
        print('usage: python -m gear_msgs_py.compiled_kernels MODULE:ATTRIBUTE', file=sys.stderr)
        return 2
    if shutil.which(os.environ.get('CC', 'cc')) is None and shutil.which('gcc') is None:
        print('no C compiler (cc/gcc) on PATH: numba.pycc needs one to link the module',
              file=sys.stderr)
        return 1
    load_kernel_set(argv[0])._compile_here()  # noqa: SLF001 - this is the child process of build()
    return 0


if __name__ == '__main__':
    # Compile from scratch: numba links the kernels' LLVM IR into the module, which a
    # kernel loaded from numba's on-disk cache no longer has.
    os.environ['NUMBA_CACHE_DIR'] = tempfile.mkdtemp(prefix='gear-kernels-numba-')
    try:
        sys.exit(_main(sys.argv[1:]))
    finally:
        shutil.rmtree(os.environ['NUMBA_CACHE_DIR'], ignore_errors=True)
