from optimizers import QuadraticProblem, minimize

result = minimize(QuadraticProblem(4), budget=8, optimizer="cmaes", n_workers=2, executor="processes",
                  seed=1, progress=False)
print("RESULT", result.best_fitness)
