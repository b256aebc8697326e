# Filled by the workbench issue.
