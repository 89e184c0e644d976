"""Print name==version for every distribution pip installed in this environment.

`pip freeze` also lists the egg-info directories that the ROS wheels carry inside them
(action_msgs, builtin_interfaces, ...); no index serves those, so pinning them breaks installs.
Only distributions whose INSTALLER is pip are real, installable requirements.
"""

import importlib.metadata

pins = {}
for dist in importlib.metadata.distributions():
    if (dist.read_text("INSTALLER") or "").strip() == "pip":
        pins[dist.metadata["Name"].lower()] = dist.version
for name in sorted(pins):
    if name == "pip":
        continue
    # The local CPU torch build is `2.13.0+cpu`; `==2.13.0` selects it and stays portable.
    print(f"{name}=={pins[name].split('+')[0] if name == 'torch' else pins[name]}")
