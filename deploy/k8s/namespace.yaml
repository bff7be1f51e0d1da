apiVersion: v1
kind: Namespace
metadata:
  name: fuzzygrasp
  labels:
    app.kubernetes.io/part-of: fuzzygrasp
