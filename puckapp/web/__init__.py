"""The players' screen: a read-only web app over the store (lane TV, shot flight, coach's tablet).

`puckapp display` serves it (puckapp/cli/display_cmd.py). urls.py has no web dependency; app.py needs
Starlette. Nothing here writes to the store.
"""
