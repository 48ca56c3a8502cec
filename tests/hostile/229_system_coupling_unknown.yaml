# exit: 2
# error: agents.0.coupling: expected one of gauss-seidel, jacobi, model-exchange
agents:
  - kind: unicycle
    positions: [[1, 2], [3, 4]]
    components:
      - {name: controller, model: unicycle_controller}
      - {name: plant, model: unicycle_plant}
    coupling: newton
