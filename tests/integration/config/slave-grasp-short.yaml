# deploy/config/slave.yaml with the short grasp scenario. Give it as an absolute path: the
# base's relative paths are anchored wrongly when -c is relative.
base: ../../../deploy/config/slave.yaml
drive:
  scenario: grasp-short.yaml
