# exit: 2
# error: YAML syntax error
agents:
	- kind: unicycle
