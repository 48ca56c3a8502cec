# exit: 2
# error: is empty
