"""``xytable bench``: the engines' cost against MuJoCo's own and against hand-written peers."""
