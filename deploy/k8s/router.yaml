# The Zenoh router: zenohd from the official eclipse/zenoh image (the release of the eclipse-zenoh
# in requirements.lock), running router.json5 from the ConfigMap with its certificates from the
# grasp-zenoh-certs Secret. One pod (Recreate: two routers with the same clients would split the
# mesh), reachable in-cluster as zenoh-router:7447 (TLS). Robots outside the cluster reach it
# through a LoadBalancer / NodePort Service on the same selector, or an ingress that passes TCP
# through. zenohd loads no plugin with this config, so the image's REST port 8000 stays closed.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: zenoh-router
  namespace: fuzzygrasp
  labels:
    app.kubernetes.io/name: zenoh-router
    app.kubernetes.io/part-of: fuzzygrasp
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: zenoh-router
  template:
    metadata:
      labels:
        app.kubernetes.io/name: zenoh-router
        app.kubernetes.io/part-of: fuzzygrasp
    spec:
      automountServiceAccountToken: false
      # zenohd handles no signal, and as PID 1 it would ignore SIGTERM, so every Recreate rollout
      # would wait out the grace period. Sharing the process namespace makes the pause container
      # PID 1, and SIGTERM stops zenohd at once (a router holds no state to drain).
      shareProcessNamespace: true
      terminationGracePeriodSeconds: 10
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: router
          image: eclipse/zenoh:1.10.2
          imagePullPolicy: IfNotPresent
          # zenohd itself rather than the image's /entrypoint.sh wrapper (which only echoes and execs it).
          command: ["/zenohd"]
          args: ["-c", "/etc/zenoh/router.json5"]
          ports:
            - name: zenoh
              containerPort: 7447
              protocol: TCP
          # The image has no Python or curl: the kubelet's own TCP connect to the listener.
          readinessProbe:
            tcpSocket:
              port: zenoh
            periodSeconds: 5
          livenessProbe:
            tcpSocket:
              port: zenoh
            initialDelaySeconds: 5
            periodSeconds: 10
          resources:
            requests:
              cpu: 250m
              memory: 128Mi
            limits:
              cpu: "2"
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/zenoh/router.json5
              subPath: router.json5
              readOnly: true
            - name: certs
              mountPath: /etc/zenoh/certs
              readOnly: true
      volumes:
        - name: config
          configMap:
            name: grasp-zenoh-config
        - name: certs
          secret:
            secretName: grasp-zenoh-certs
            defaultMode: 0440
            items:
              - key: ca.pem
                path: ca.pem
              - key: router.pem
                path: router.pem
              - key: router.key
                path: router.key
---
apiVersion: v1
kind: Service
metadata:
  name: zenoh-router
  namespace: fuzzygrasp
  labels:
    app.kubernetes.io/name: zenoh-router
    app.kubernetes.io/part-of: fuzzygrasp
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: zenoh-router
  ports:
    - name: zenoh
      port: 7447
      targetPort: zenoh
      protocol: TCP
