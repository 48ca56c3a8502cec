# exit: 2
# error: expected a mapping at the top level
- kind: unicycle
- kind: unicycle
