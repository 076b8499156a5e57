"""A plugin whose import fails with something other than ImportError (a bug in the plugin)."""

raise RuntimeError("planted failure while importing a plugin")
