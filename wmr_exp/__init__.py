"""wmr_exp: experiments and reports for Ye & Wang (2020), adaptive sliding-mode control of a WMR."""

__version__ = "0.1.0"


def __getattr__(name):
    # wmr_exp.run is loaded on first use, so that importing wmr_exp.core stays light
    if name in ("run", "RunResult"):
        from .experiment import runner as app

        return getattr(app, name)
    if name in ("load_sweep", "Sweep"):  # the workbench (wmr_exp.workbench), also loaded on first use
        from . import workbench

        return getattr(workbench, name)
    raise AttributeError(f"module 'wmr_exp' has no attribute {name!r}")


__all__ = ["run", "RunResult", "load_sweep", "Sweep", "__version__"]
