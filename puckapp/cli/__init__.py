"""puckapp.cli"""
