"""puckapp.capture"""
