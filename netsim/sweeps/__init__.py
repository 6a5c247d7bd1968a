"""Monte-Carlo sweeps (the layer above experiments): many runs of experiment
files, on a laptop's cores or a Dask cluster, and their report.

Owns: the sweep file model, its expansion into runs and seeds, validation
against the experiments, the journal, the summary and manifest, the
executors (in-process, local worker pool, Dask) and the report.
May import: ``netsim.experiments`` and every layer below it.
"""
# the modules, lowest first (each imports only those above it in this list):
# spec, patterns, seeds, runs, expansion, checks, plugins, loading    the sweep file
# jsonio, journal, summary, executor, manifest, lock                  the output folder
# worker, inline, local_pool, dask_pool, progress                     the executors
# runner, sweep_command                                               netsim sweep
# stats, report_data, analysis, report_tables, report_plots, report_view,
#   report_command                                                    netsim report
from ..errors import ReportError, SweepError
from .analysis import analyse
from .dask_pool import DaskPool
from .executor import Executor, PoolError, Result, failed, now_iso
from .expansion import expand_parameters, make_points, make_runs
from .inline import InlinePool
from .journal import Journal, journal_entry
from .loading import load_sweep
from .local_pool import SINGLE_THREAD_ENV, LocalPool
from .manifest import package_versions
from .patterns import METRIC_RE, dotted, path_glob
from .plugins import import_plugin
from .progress import RunProgress
from .report_command import report
from .report_data import DEFAULT_METRICS, SweepData, headline_metrics, load, metric_values
from .report_tables import format_analysis
from .report_view import ViewPlan, ViewRun, plan_view, write_view
from .runner import SweepOutcome, default_workers, run_sweep
from .runs import WALL_CLOCK_METRICS, Run, Sweep
from .seeds import run_seed
from .spec import ParameterSpec, RangeSpec, SampleSpec, SweepFile, VariantSpec
from .stats import cell_stats, paired_stats, t_interval, wilcoxon_p
from .summary import (SKIPPED_METRICS, compare_summaries, deterministic_columns, flatten,
                      summary_rows, summary_table, write_summary)
from .sweep_command import describe
from .worker import execute

__all__ = [name for name in dir() if not name.startswith("_")]
