# Hydra's default job logging (console and the run folder's wmr_exp.log), but the file is opened
# only when a job logs something (delay): Hydra then writes nothing into a run folder before the
# job runs, so a folder that cannot be written fails that run alone (wmr_exp.cli), not the sweep.
version: 1
formatters:
  simple:
    format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
handlers:
  console:
    class: logging.StreamHandler
    formatter: simple
    stream: ext://sys.stdout
  file:
    class: logging.FileHandler
    formatter: simple
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    delay: true
root:
  level: INFO
  handlers: [console, file]

disable_existing_loggers: false
