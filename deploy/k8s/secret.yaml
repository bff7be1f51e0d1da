# Placeholders only. Replace before applying, e.g.:
#   deploy/zenoh/make-certs.sh /secure/certs
#   kubectl -n fuzzygrasp create secret generic grasp-zenoh-certs \
#     $(for f in ca.pem router.pem router.key planner.pem planner.key; do echo --from-file=/secure/certs/$f; done) \
#     --dry-run=client -o yaml | kubectl apply -f -
#   kubectl -n fuzzygrasp create secret generic grasp-auth \
#     --from-literal=token="$(openssl rand -hex 32)" --dry-run=client -o yaml | kubectl apply -f -
# The CA key (ca.key) is never put in the cluster. kustomization.yaml does not include this file.
apiVersion: v1
kind: Secret
metadata:
  name: grasp-auth
  namespace: fuzzygrasp
  labels:
    app.kubernetes.io/part-of: fuzzygrasp
type: Opaque
stringData:
  token: REPLACE-WITH-A-RANDOM-TOKEN
---
apiVersion: v1
kind: Secret
metadata:
  name: grasp-zenoh-certs
  namespace: fuzzygrasp
  labels:
    app.kubernetes.io/part-of: fuzzygrasp
type: Opaque
stringData:
  ca.pem: REPLACE-WITH-ca.pem
  router.pem: REPLACE-WITH-router.pem
  router.key: REPLACE-WITH-router.key
  planner.pem: REPLACE-WITH-planner.pem
  planner.key: REPLACE-WITH-planner.key
