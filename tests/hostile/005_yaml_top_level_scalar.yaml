# exit: 2
# error: expected a mapping at the top level
just some text
