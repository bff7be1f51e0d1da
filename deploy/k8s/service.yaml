# The grasp-planning replicas: stateless, zenoh client mode (they connect to zenoh-router:7447 and
# listen on nothing), HTTP on :8000 behind the grasp-service Service. Scale with the HPA below or
# `kubectl -n fuzzygrasp scale deployment/grasp-service --replicas=N`: a new pod declares its
# queryables and liveliness token and the SDK starts using it within a second.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: grasp-service
  namespace: fuzzygrasp
  labels:
    app.kubernetes.io/name: grasp-service
    app.kubernetes.io/part-of: fuzzygrasp
spec:
  replicas: 3
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: grasp-service
  template:
    metadata:
      labels:
        app.kubernetes.io/name: grasp-service
        app.kubernetes.io/part-of: fuzzygrasp
    spec:
      automountServiceAccountToken: false
      # SIGTERM: the replica withdraws its liveliness token, finishes in-flight plans
      # (GRASP_SHUTDOWN_GRACE_S=20) and exits; 30 s leaves margin.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: service
          image: fuzzygrasp/service:0.1.0
          imagePullPolicy: IfNotPresent
          env:
            - name: GRASP_REPLICA_ID
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: GRASP_HTTP_HOST
              value: 0.0.0.0
            - name: GRASP_HTTP_PORT
              value: "8000"
            - name: GRASP_ZENOH_MODE
              value: client
            - name: GRASP_ZENOH_LISTEN
              value: ""
            - name: GRASP_ZENOH_CONNECT
              value: tls/zenoh-router:7447
            - name: GRASP_ZENOH_CONFIG
              value: /etc/zenoh/service-client.json5
            - name: GRASP_WORKERS
              value: "2"
            - name: GRASP_SHUTDOWN_GRACE_S
              value: "20"
            - name: GRASP_AUTH_TOKEN
              valueFrom:
                secretKeyRef:
                  name: grasp-auth
                  key: token
          ports:
            - name: http
              containerPort: 8000
              protocol: TCP
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          resources:
            # Two planner workers, each about one core at full load; 640x480 frames.
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/zenoh/service-client.json5
              subPath: service-client.json5
              readOnly: true
            - name: certs
              mountPath: /etc/zenoh/certs
              readOnly: true
            - name: tmp
              mountPath: /tmp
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
              - key: planner.pem
                path: planner.pem
              - key: planner.key
                path: planner.key
        - name: tmp
          emptyDir:
            medium: Memory
            sizeLimit: 256Mi
---
apiVersion: v1
kind: Service
metadata:
  name: grasp-service
  namespace: fuzzygrasp
  labels:
    app.kubernetes.io/name: grasp-service
    app.kubernetes.io/part-of: fuzzygrasp
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: grasp-service
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: grasp-service
  namespace: fuzzygrasp
  labels:
    app.kubernetes.io/name: grasp-service
    app.kubernetes.io/part-of: fuzzygrasp
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: grasp-service
  minReplicas: 3
  maxReplicas: 12
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 30
      policies:
        - type: Pods
          value: 2
          periodSeconds: 30
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - type: Pods
          value: 1
          periodSeconds: 60
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: grasp-service
  namespace: fuzzygrasp
  labels:
    app.kubernetes.io/name: grasp-service
    app.kubernetes.io/part-of: fuzzygrasp
spec:
  minAvailable: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: grasp-service
