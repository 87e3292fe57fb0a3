"""wmr_exp: experiments and reports for Ye & Wang (2020), adaptive sliding-mode control of a WMR."""

__version__ = "0.1.0"
