# A task of your own, loaded by import path (docs/extending.md, "Your own task"):
#   mpadapt run task=custom task.target=my_tasks:CircleReach task.params.angle=90 algorithm=reps
name: custom
target: null    # import path package.module:Name of a Task subclass (or protocol class, or function)
params: {}      # its keyword arguments: task.params.KEY=VALUE
