"""The application on top of the simulation (``hexapod_gym``) and the generic optimisers (``optimizers``).

Layers, each importing only the ones below it::

    hexapod_gym.app    the main job (runs), the Pareto run (pareto_run), the command line (cli), the run
                       directory (rundir), a design study's problem and run-directory copy (study), and the
                       problems that bind the simulation to the optimiser protocol (problem: HexapodProblem,
                       mo_problem: HexapodMOProblem)
    optimizers         black-box optimisers, executors, the run store: no robot in it
    hexapod_gym        robot, simulation, objectives, fitness, envs: no optimiser in it

Importing ``hexapod_gym`` (or its envs) never imports ``optimizers`` or this package; importing this
package's modules does.  This ``__init__`` imports nothing, so that ``hexapod-gym --help`` stays fast.
"""
