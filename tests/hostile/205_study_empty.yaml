# exit: 2
# error: is empty; expected a mapping with at least 'scenario' and 'axes'
# args: study {file} --out {tmp}/s
